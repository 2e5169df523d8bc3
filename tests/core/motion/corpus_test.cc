#include "core/motion/corpus.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <filesystem>
#include <fstream>

#include "core/io/npy_tensor.h"
#include "core/io/npz.h"
#include "core/motion/amass_import.h"
#include "core/motion/bvh_export.h"
#include "core/motion/corpus_builder.h"
#include "core/motion/manifest.h"
#include "tests/core/motion/motion_test_util.h"

namespace motionprior::motion {
namespace {

// `clips` random clips "clip0", "clip1", ... of first_frames, first_frames + 1,
// ... frames at 30 fps; the last one in the validation split.
Corpus SmallCorpus(int clips, int64_t first_frames) {
  Corpus corpus;
  corpus.body_model = "box";
  corpus.fps = 30;
  for (int i = 0; i < clips; ++i) {
    corpus.clips.push_back(RandomMotion(first_frames + i, 30.0, 4, i));
    ClipInfo info;
    info.name = "clip" + std::to_string(i);
    info.subject = std::to_string(i);
    info.rig = "r";
    info.description = "caf\xc3\xa9";
    info.split = i == clips - 1 ? Split::kValidation : Split::kTrain;
    corpus.info.push_back(info);
  }
  return corpus;
}

TEST(CorpusTest, WriteLoadRoundTrip) {
  testing::TempDir dir;
  const Corpus corpus = SmallCorpus(3, 10);
  ASSERT_TRUE(WriteCorpus(corpus, dir.File("c.npz")).ok());
  auto loaded = LoadCorpus(dir.File("c.npz"));
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  ASSERT_EQ(loaded->clips.size(), 3u);
  EXPECT_EQ(loaded->Indices(Split::kValidation), (std::vector<int64_t>{2}));
  EXPECT_EQ(loaded->Clips(Split::kTrain).size(), 2u);
  EXPECT_EQ(loaded->Frames(Split::kTrain), 21);
  absl::StatusOr<BodyMotion> by_name = loaded->Clip("clip1");
  ASSERT_TRUE(by_name.ok()) << by_name.status();
  EXPECT_EQ(by_name->num_frames(), 11);
  const absl::Status missing = loaded->Clip("clip9").status();
  EXPECT_EQ(missing.code(), absl::StatusCode::kNotFound);
  EXPECT_NE(missing.message().find("clip9"), std::string::npos) << missing;
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(at::equal(loaded->clips[i].rotations, corpus.clips[i].rotations));
    EXPECT_TRUE(at::equal(loaded->clips[i].translation, corpus.clips[i].translation));
    EXPECT_TRUE(at::allclose(loaded->clips[i].betas, corpus.clips[i].betas));
    EXPECT_EQ(loaded->info[i].name, corpus.info[i].name);
    EXPECT_TRUE(ValidateBodyMotion(loaded->clips[i]).ok());
  }
  EXPECT_EQ(loaded->info[0].description, "caf\xc3\xa9");
  EXPECT_FALSE(LoadCorpus(dir.File("missing.npz")).ok());
}

// The compact file (int16 frame-to-frame differences of the 6D rotations)
// gives the rotations back to the quantum, wrap-around included: a component
// jumping from -1 to +1 between frames differs by 65534 quanta.
TEST(CorpusTest, QuantizedRotationsRoundTripWithinTheQuantum) {
  testing::TempDir dir;
  Corpus corpus = SmallCorpus(2, 40);
  at::Tensor jumpy = corpus.clips[0].rotations.clone();
  jumpy[3][0][0] = -1.0f;
  jumpy[4][0][0] = 1.0f;
  jumpy[5][0][0] = -1.0f;
  corpus.clips[0].rotations = jumpy;
  ASSERT_TRUE(WriteCorpus(corpus, dir.File("plain.npz")).ok());
  ASSERT_TRUE(WriteCorpus(corpus, dir.File("compact.npz"), {.quantize_rotations = true}).ok());
  auto loaded = LoadCorpus(dir.File("compact.npz"));
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  ASSERT_EQ(loaded->clips.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    const double error = (loaded->clips[i].rotations - corpus.clips[i].rotations).abs().max().item<double>();
    EXPECT_LE(error, 0.5 / 32767 + 1e-7) << "clip " << i;
    EXPECT_TRUE(at::equal(loaded->clips[i].translation, corpus.clips[i].translation));
    EXPECT_EQ(loaded->info[i].split, corpus.info[i].split);
  }
  EXPECT_FLOAT_EQ(loaded->clips[0].rotations[4][0][0].item<float>(), 1.0f);
  EXPECT_FLOAT_EQ(loaded->clips[0].rotations[5][0][0].item<float>(), -1.0f);
  EXPECT_LT(std::filesystem::file_size(dir.File("compact.npz")), std::filesystem::file_size(dir.File("plain.npz")));
}

TEST(ManifestTest, ParsesQuotedFields) {
  auto rows = ParseManifest(
      "path,rig,subject,description,fps,same_take_as\r\n"
      "a.bvh,r1,01,\"walk, then \"\"run\"\"\",60,\n"
      "b.bvh,r1,02,\"two\nlines\",,a.bvh\n",
      "m.csv");
  ASSERT_TRUE(rows.ok()) << rows.status();
  ASSERT_EQ(rows->size(), 2u);
  EXPECT_EQ((*rows)[0].description, "walk, then \"run\"");
  EXPECT_EQ((*rows)[0].fps, 60.0);
  EXPECT_EQ((*rows)[1].same_take_as, "a.bvh");
  auto bad = ParseManifest("path,rig\na,b\n", "m.csv");
  EXPECT_NE(std::string(bad.status().message()).find("no 'subject' column"), std::string::npos);
  bad = ParseManifest("path,rig,subject\na,b\n", "m.csv");
  EXPECT_NE(std::string(bad.status().message()).find("m.csv:2: 2 fields, the header has 3"), std::string::npos);
}

// A manifest of generated BVH files in the body skeleton (rig smpl_bvh) plus
// a broken file: the corpus builds, the broken row is listed as skipped.
TEST(CorpusBuilderTest, BuildsSplitsAndSkipsBrokenFiles) {
  testing::TempDir dir;
  const body::BodyModel model = BoxModel();
  std::filesystem::create_directories(dir.File("maps"));
  std::string joints;
  for (const auto name : body::SmplJointNames()) {
    joints += (joints.empty() ? "\"" : ", \"") + std::string(name) + "\": \"" + std::string(name) + "\"";
  }
  std::ofstream(dir.File("maps/smpl_bvh.json"))
      << "{\"rig\": \"smpl_bvh\", \"units_to_metres\": 1.0, \"joints\": {" << joints << "}}";
  for (int i = 0; i < 4; ++i) {
    const BodyMotion m = RandomMotion(61, 60.0, 4, 30 + i);
    auto text = BodyMotionToBvh(m, model);
    ASSERT_TRUE(text.ok());
    gzFile f = gzopen(dir.File("c" + std::to_string(i) + ".bvh.gz").c_str(), "wb");
    gzwrite(f, text->data(), text->size());
    gzclose(f);
  }
  std::ofstream(dir.File("broken.bvh")) << "HIERARCHY\nROOT pelvis\n{\n";
  std::ofstream(dir.File("manifest.csv")) << "path,format,dataset,rig,subject,fps,same_take_as\n"
                                             "c0.bvh.gz,bvh,D,smpl_bvh,s1,60,\n"
                                             "c1.bvh.gz,bvh,D,smpl_bvh,s2,60,c0.bvh\n"
                                             "c2.bvh.gz,bvh,D,smpl_bvh,s3,0,\n"
                                             "c3.bvh.gz,bvh,D,unknown_rig,s3,0,\n"
                                             "broken.bvh,bvh,D,smpl_bvh,s4,0,\n";
  CorpusBuildOptions options;
  options.manifest_path = dir.File("manifest.csv");
  options.joint_map_dir = dir.File("maps");
  options.validation_subjects = {"D:s2"};
  options.linked_subjects.clear();
  CorpusBuildSummary summary;
  int64_t calls = 0;
  auto corpus = BuildCorpus(options, model, &summary, [&](int64_t, int64_t, const std::string&) { ++calls; });
  ASSERT_TRUE(corpus.ok()) << corpus.status();
  EXPECT_EQ(calls, 6);
  ASSERT_EQ(corpus->clips.size(), 3u);
  // s1 and s2 share a take: both in validation.
  EXPECT_EQ(corpus->info[0].split, Split::kValidation);
  EXPECT_EQ(corpus->info[1].split, Split::kValidation);
  EXPECT_EQ(corpus->info[2].split, Split::kTrain);
  // Resampled from 60 to 30 fps: 1 s -> 31 frames.
  EXPECT_EQ(corpus->clips[0].num_frames(), 31);
  EXPECT_EQ(corpus->clips[0].fps, 30.0);
  ASSERT_EQ(summary.skipped.size(), 2u);
  EXPECT_EQ(summary.skipped[0].path, "c3.bvh.gz");
  EXPECT_NE(summary.skipped[0].reason.find("no joint map for rig 'unknown_rig'"), std::string::npos);
  EXPECT_EQ(summary.skipped[1].path, "broken.bvh");
  EXPECT_NE(summary.skipped[1].reason.find("broken.bvh:3: unexpected end of file"), std::string::npos)
      << summary.skipped[1].reason;
  EXPECT_NE(summary.BriefReport().find("broken.bvh"), std::string::npos);
  EXPECT_TRUE(summary.warnings.empty()) << summary.warnings[0].second;
  EXPECT_NE(summary.BriefReport().find("retargeting warnings: 0"), std::string::npos);
  EXPECT_EQ(summary.by_split.at("validation").first, 2);
  EXPECT_LT(summary.quality_clips.at("smpl_bvh"), 4);
  ASSERT_EQ(summary.clip_quality.size(), 3u);
  EXPECT_LT(summary.clip_quality[0].max_degrees, 0.01);
  EXPECT_NE(summary.QualityCsv().find("c2.bvh.gz,smpl_bvh,61,"), std::string::npos) << summary.QualityCsv();

  // A validation subject that no row has is a typo, not an empty split.
  options.validation_subjects = {"D:s9"};
  auto typo = BuildCorpus(options, model, nullptr);
  ASSERT_FALSE(typo.ok());
  EXPECT_EQ(typo.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(typo.status().message()).find("validation_subjects: 'D:s9' is not a subject of the 5 clips"),
            std::string::npos)
      << typo.status();
}

// One missing joint map skips every file of its rig for one reason: the
// report says it once, with the first file and how many more.
TEST(CorpusBuilderTest, TheReportSummarizesSkippedFilesByReason) {
  CorpusBuildSummary summary;
  for (int i = 0; i < 5; ++i) summary.skipped.push_back({"x" + std::to_string(i) + ".bvh", "no joint map for rig 'r'"});
  summary.skipped.push_back({"y.bvh", "y.bvh:3: unexpected end of file"});
  const std::string report = summary.BriefReport();
  EXPECT_NE(report.find("skipped: 6\n"), std::string::npos) << report;
  EXPECT_NE(report.find("  x0.bvh and 4 more files: no joint map for rig 'r'\n"), std::string::npos) << report;
  EXPECT_EQ(report.find("x1.bvh"), std::string::npos) << report;
  EXPECT_NE(report.find("  y.bvh: y.bvh:3: unexpected end of file\n"), std::string::npos) << report;
}

TEST(AmassImportTest, TakesBodyJointsAndTurnsZUpToYUp) {
  testing::TempDir dir;
  const body::BodyModel model = BoxModel();
  auto target = RetargetTarget::FromBodyModel(model);
  ASSERT_TRUE(target.ok());
  const int64_t frames = 5;
  at::Tensor poses = (at::rand({frames, 156}, at::kDouble) - 0.5);
  at::Tensor trans = at::rand({frames, 3}, at::kDouble);
  at::Tensor betas = at::zeros({16}, at::kDouble);
  std::map<std::string, io::NpyArray> arrays;
  arrays["poses"] = io::TensorToNpy(poses);
  arrays["trans"] = io::TensorToNpy(trans);
  arrays["betas"] = io::TensorToNpy(betas);
  const double rate = 120.0;
  arrays["mocap_framerate"] = io::NpyArray::FromFloat64({}, &rate);
  ASSERT_TRUE(io::WriteNpz(dir.File("a.npz"), arrays).ok());
  auto m = ReadAmass(dir.File("a.npz"), *target);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->fps, 120.0);
  EXPECT_EQ(m->num_frames(), frames);
  // Joint 1 (left hip) is taken as is.
  const at::Tensor hip = geometry::AxisAngleToMatrix(poses.narrow(1, 3, 3));
  EXPECT_LT((geometry::SixDToMatrix(m->rotations.select(1, 1).to(at::kDouble)) - hip).abs().max().item<double>(), 1e-5);
  // Y-up pelvis = A (J + trans) with A: (x, y, z) -> (x, z, -y).
  const at::Tensor pelvis = model.RestJoints(model.ShapedVertices(at::zeros({4}, at::kDouble)))[0];
  const at::Tensor world = pelvis + trans;
  const at::Tensor expected = at::stack({world.select(1, 0), world.select(1, 2), -world.select(1, 1)}, 1);
  EXPECT_LT((m->translation.to(at::kDouble) + pelvis - expected).abs().max().item<double>(), 1e-5);
  arrays.erase("mocap_framerate");
  ASSERT_TRUE(io::WriteNpz(dir.File("b.npz"), arrays).ok());
  EXPECT_FALSE(ReadAmass(dir.File("b.npz"), *target).ok());
}

}  // namespace
}  // namespace motionprior::motion
