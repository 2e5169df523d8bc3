// motionprior-complete (tools/complete.cc) run as a user runs it: generated
// cloud files in (.npz, a folder of .xyz with timestamps.txt), BVH / .npz /
// OBJ out, and its exit codes (0 ok, 2 bad input, 3 not found).

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/completion/synthetic_clouds.h"
#include "core/io/point_cloud_files.h"
#include "core/motion/body_motion_io.h"
#include "core/motion/bvh_export.h"
#include "core/motion/bvh_import.h"
#include "core/motion/resample.h"
#include "gtest/gtest.h"
#include "tests/core/model/synthetic_motion.h"
#include "tests/support/test_support.h"

namespace motionprior {
namespace {

const std::string kSource = MOTIONPRIOR_SOURCE_DIR;

class CompleteToolTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    auto body = body::BodyModel::Load(kSource + "/models/open_body.npz");
    ASSERT_TRUE(body.ok()) << body.status();
    // 1 s of motion seen at 10 fps: 11 clouds of 200 points.
    const motion::BodyMotion truth = testing::SyntheticMotion(31, 30.0, 3);
    auto observed = motion::ResampleToFps(truth, 10.0);
    ASSERT_TRUE(observed.ok()) << observed.status();
    geometry::SurfaceSamplingOptions sampling;
    sampling.points_per_frame = 200;
    sampling.noise_std = 0.003;
    auto clouds = completion::SampleMotionClouds(*body, *observed, sampling);
    ASSERT_TRUE(clouds.ok()) << clouds.status();
    std::vector<io::PointCloudFrame> frames;
    std::filesystem::create_directories(dir_->File("xyz"));
    std::ofstream stamps(dir_->File("xyz/timestamps.txt"));
    for (size_t f = 0; f < clouds->points.size(); ++f) {
      const at::Tensor p = clouds->points[f].contiguous();
      frames.push_back({clouds->timestamps[f], std::vector<float>(p.data_ptr<float>(), p.data_ptr<float>() + p.numel())});
      const std::string name = "frame_" + std::to_string(100 + f) + ".xyz";
      std::ofstream xyz(dir_->File("xyz/" + name));
      for (int64_t i = 0; i < p.size(0); ++i) xyz << p[i][0].item<float>() << " " << p[i][1].item<float>() << " " << p[i][2].item<float>() << "\n";
      stamps << name << " " << clouds->timestamps[f] << "\n";
    }
    ASSERT_TRUE(io::WritePointCloudsNpz(dir_->File("clouds.npz"), frames).ok());
    frames[4].points_m[7] = std::nanf("");
    ASSERT_TRUE(io::WritePointCloudsNpz(dir_->File("nan.npz"), frames).ok());
  }
  static void TearDownTestSuite() { delete dir_; }

  // Runs motionprior-complete from the repository root (its default model paths) with `args`.
  static int Run(const std::string& args, std::string* out = nullptr) {
    return RunTool(MOTIONPRIOR_COMPLETE_BINARY, args, out);
  }
  static int RunTool(const std::string& binary, const std::string& args, std::string* out = nullptr) {
    return testing::RunShellLogged("cd " + kSource + " && " + binary + " " + args, dir_->File("tool.out"), out);
  }

  static testing::TempDir* dir_;
};
testing::TempDir* CompleteToolTest::dir_ = nullptr;

// The per-frame baseline needs no trained model: fast enough to check every
// output format.
TEST_F(CompleteToolTest, WritesBvhNpzAndObjAtTheRequestedRate) {
  std::string out;
  ASSERT_EQ(Run(dir_->File("clouds.npz") + " --method per_frame --fit-iterations 10 --fps 30 -o " +
                    dir_->File("out.bvh") + " -o " + dir_->File("out.npz") + " --obj-dir " + dir_->File("obj") +
                    " --every-nth 10",
                &out),
            0)
      << out;
  EXPECT_NE(out.find("11 clouds over 1.00 s"), std::string::npos) << out;
  EXPECT_NE(out.find("per-frame fit: 11 frames"), std::string::npos) << out;  // the summary
  auto npz = motion::ReadBodyMotionNpz(dir_->File("out.npz"));
  ASSERT_TRUE(npz.ok()) << npz.status();
  EXPECT_EQ(npz->num_frames(), 31);  // 0 .. 1 s at 30 fps
  EXPECT_NEAR(npz->timestamps[30].item<double>(), 1.0, 1e-5);
  auto skeleton = motion::ReadBvh(dir_->File("out.bvh"));
  ASSERT_TRUE(skeleton.ok()) << skeleton.status();
  auto bvh = motion::SmplBvhToBodyMotion(*skeleton, npz->betas);
  ASSERT_TRUE(bvh.ok()) << bvh.status();
  EXPECT_EQ(bvh->num_frames(), 31);
  EXPECT_TRUE(torch::allclose(bvh->translation, npz->translation, 1e-3, 1e-3));
  int objs = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir_->File("obj"))) objs += entry.path().extension() == ".obj";
  EXPECT_EQ(objs, 4);  // frames 0, 10, 20, 30
}

TEST_F(CompleteToolTest, ReadsAFolderOfXyzFiles) {
  std::string out;
  ASSERT_EQ(Run(dir_->File("xyz") + " --method per_frame --fit-iterations 5 --timestamps 0.1,0.35,0.6 -q -o " +
                    dir_->File("xyz.npz"),
                &out),
            0)
      << out;
  auto npz = motion::ReadBodyMotionNpz(dir_->File("xyz.npz"));
  ASSERT_TRUE(npz.ok()) << npz.status();
  ASSERT_EQ(npz->num_frames(), 3);
  EXPECT_NEAR(npz->timestamps[1].item<double>(), 0.35, 1e-6);
}

// The default method: the shipped prior, a few iterations, no init encoder.
TEST_F(CompleteToolTest, CompletesWithTheShippedPrior) {
  std::string out;
  ASSERT_EQ(Run(dir_->File("clouds.npz") + " --init-encoder '' --iterations 3 --fps 10 -o " + dir_->File("latent.npz"),
                &out),
            0)
      << out;
  EXPECT_NE(out.find("completion:"), std::string::npos) << out;  // the summary line
  auto npz = motion::ReadBodyMotionNpz(dir_->File("latent.npz"));
  ASSERT_TRUE(npz.ok()) << npz.status();
  EXPECT_EQ(npz->num_frames(), 11);
  EXPECT_TRUE(torch::isfinite(npz->rotations).all().item<bool>());
}

TEST_F(CompleteToolTest, BadInputGetsAClearErrorAndExitCode) {
  std::string out;
  EXPECT_EQ(Run(dir_->File("nan.npz") + " --method per_frame -o " + dir_->File("x.npz"), &out), 2);
  EXPECT_NE(out.find("finite"), std::string::npos) << out;
  EXPECT_EQ(Run(dir_->File("missing.npz") + " -o " + dir_->File("x.npz"), &out), 3) << out;
  EXPECT_EQ(Run(dir_->File("clouds.npz") + " --method per_frame --timestamps 0.5,0.2 -o " + dir_->File("x.npz"), &out),
            2);
  EXPECT_NE(out.find("--timestamps"), std::string::npos) << out;
  EXPECT_EQ(Run(dir_->File("clouds.npz") + " -o " + dir_->File("x.txt"), &out), 2);
  EXPECT_NE(out.find(".bvh or .npz"), std::string::npos) << out;
  EXPECT_EQ(Run(dir_->File("clouds.npz") + " --method magic -o " + dir_->File("x.npz"), &out), 2);
  EXPECT_FALSE(std::filesystem::exists(dir_->File("x.npz")));
}

// motionprior-sample-clouds makes the clouds of a known motion that the
// completion tool then takes.
TEST_F(CompleteToolTest, SampleCloudsMakesInputForTheCompleteTool) {
  const motion::BodyMotion truth = testing::SyntheticMotion(61, 30.0, 5);  // 2 s
  ASSERT_TRUE(motion::WriteBodyMotionNpz(dir_->File("truth.npz"), truth).ok());
  std::string out;
  ASSERT_EQ(RunTool(MOTIONPRIOR_SAMPLE_CLOUDS_BINARY,
                    dir_->File("truth.npz") + " --fps 5 --points 150 --start 0.5 --duration 1 -o " +
                        dir_->File("sampled.npz"),
                    &out),
            0)
      << out;
  EXPECT_NE(out.find("6 clouds of 150 points"), std::string::npos) << out;
  auto frames = io::ReadPointClouds(dir_->File("sampled.npz"));
  ASSERT_TRUE(frames.ok()) << frames.status();
  ASSERT_EQ(frames->size(), 6u);  // 0.5 .. 1.5 s at 5 fps
  const double t0 = truth.timestamps[0].item<double>();
  for (size_t f = 0; f < frames->size(); ++f) {
    const io::PointCloudFrame& frame = (*frames)[f];
    EXPECT_NEAR(frame.timestamp_s, t0 + 0.5 + 0.2 * f, 1e-5);
    ASSERT_EQ(frame.num_points(), 150);
    // The cloud sits on the body: its centroid near the root at that time.
    const int64_t source_frame = static_cast<int64_t>(std::lround((0.5 + 0.2 * f) * 30));
    double centroid[3] = {0, 0, 0};
    for (int64_t i = 0; i < 150; ++i) {
      for (int a = 0; a < 3; ++a) centroid[a] += frame.points_m[3 * i + a] / 150;
    }
    const double dx = centroid[0] - truth.translation[source_frame][0].item<double>();
    const double dz = centroid[2] - truth.translation[source_frame][2].item<double>();
    EXPECT_LT(std::hypot(dx, dz), 0.3) << "frame " << f;
  }
  ASSERT_EQ(Run(dir_->File("sampled.npz") + " --method per_frame --fit-iterations 5 --fps 10 -q -o " +
                    dir_->File("sampled_out.npz"),
                &out),
            0)
      << out;

  EXPECT_EQ(RunTool(MOTIONPRIOR_SAMPLE_CLOUDS_BINARY, dir_->File("missing.npz") + " -o " + dir_->File("y.npz"), &out), 3)
      << out;
  EXPECT_EQ(RunTool(MOTIONPRIOR_SAMPLE_CLOUDS_BINARY,
                    dir_->File("truth.npz") + " --points 0 -o " + dir_->File("y.npz"), &out),
            2);
  EXPECT_NE(out.find("--points"), std::string::npos) << out;
  EXPECT_EQ(RunTool(MOTIONPRIOR_SAMPLE_CLOUDS_BINARY,
                    dir_->File("truth.npz") + " --start 5 -o " + dir_->File("y.npz"), &out),
            2);
  EXPECT_NE(out.find("fall in the window"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(dir_->File("y.npz")));
}

}  // namespace
}  // namespace motionprior
