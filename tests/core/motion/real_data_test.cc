// Tests on the real shared mocap files (../shared/data/mocap); they skip with
// a message when the folder is missing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "core/body/body_model.h"
#include "core/motion/clip_importer.h"
#include "core/motion/joint_map.h"
#include "core/motion/joint_map_suggestion.h"
#include "core/motion/resample.h"
#include "core/motion/retarget.h"
#include "tests/core/motion/motion_test_util.h"

namespace motionprior::motion {
namespace {

// The project's default body model when it is there (found from this
// source file's location), else the box model.
body::BodyModel TestModel() {
  std::string root = __FILE__;
  root = root.substr(0, root.rfind("tests/core/motion/"));
  for (const std::string& path : {root + "models/open_body.npz", std::string("models/open_body.npz")}) {
    if (std::filesystem::exists(path)) {
      auto model = body::BodyModel::Load(path);
      if (model.ok()) return *std::move(model);
    }
  }
  return BoxModel();
}

struct Case {
  const char* file;
  const char* rig;
  double fps;
};

class RealDataTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto library = JointMapLibrary::Load(DefaultJointMapDir());
    ASSERT_TRUE(library.ok()) << library.status();
    maps_ = *std::move(library);
    auto target = RetargetTarget::FromBodyModel(model_);
    ASSERT_TRUE(target.ok()) << target.status();
    target_ = *std::move(target);
  }
  body::BodyModel model_ = TestModel();
  JointMapLibrary maps_;
  RetargetTarget target_;
};

TEST_F(RealDataTest, EveryRigRetargetsWithinGoals) {
  MP_SKIP_WITHOUT_SHARED_DATA(shared);
  ClipImporter importer(&maps_, &target_);
  for (const Case& c :
       {Case{"cmu_mb/02_01.bvh.gz", "cmu_mb", 0}, Case{"cmu_daz/60_01.bvh.gz", "cmu_daz", 60},
        Case{"cmu_daz2/02_02.bvh.gz", "cmu_daz2", 0}, Case{"cmu_iclone_cc/01_08.bvh.gz", "cmu_iclone_cc", 0},
        Case{"cmu_iclone_cc/02_01.bvh.gz", "cmu_iclone_cc", 0},
        Case{"hdm05/amc/HDM_bd_lieDownFloor_001_120.amc.gz", "hdm05", 0},
        Case{"cmu_asf/amc/03_03.amc.gz", "cmu_asf", 120}, Case{"reactidle/002_genuine.bvh.gz", "reactidle", 24}}) {
    SCOPED_TRACE(c.file);
    ClipRequest request{shared + "/mocap/" + c.file, MotionFormat::kAuto, c.rig, c.fps, ""};
    RetargetSummary summary;
    auto motion = importer.Import(request, &summary);
    ASSERT_TRUE(motion.ok()) << motion.status();
    std::printf("%s\n", summary.BriefReport().c_str());
    EXPECT_LT(summary.MeanDegrees(), 3.0);
    EXPECT_LT(summary.MaxDegrees(), 15.0);
    if (c.fps > 0) {
      EXPECT_EQ(motion->fps, c.fps);
    }
    // Feet near the floor: the lowest ankle over the clip is within 20 cm of y = 0.
    auto posed = model_.Pose(motion->betas.unsqueeze(0), ModelledToSmplRotations(motion->rotations).unsqueeze(0),
                             motion->translation.unsqueeze(0), {.compute_vertices = false});
    ASSERT_TRUE(posed.ok()) << posed.status();
    const double lowest = posed->joints[0].narrow(1, body::kLeftAnkle, 2).select(2, 1).min().item<double>();
    EXPECT_LT(std::abs(lowest), 0.2) << "lowest ankle at " << lowest << " m";
    // Every performer's legs are 0.6-1.05 m (ReActIdle: 0.67; ReActIdle's position channels
    // repeat its OFFSETs: added, they would double every bone).
    EXPECT_GT(summary.source_leg_length, 0.6);
    EXPECT_LT(summary.source_leg_length, 1.05);
  }
}

TEST_F(RealDataTest, DazRestRampIsCut) {
  MP_SKIP_WITHOUT_SHARED_DATA(shared);
  ClipImporter importer(&maps_, &target_);
  ClipRequest request{shared + "/mocap/cmu_daz/60_01.bvh.gz", MotionFormat::kAuto, "cmu_daz", 60.0, ""};
  auto skeleton = importer.ReadSkeleton(request);
  ASSERT_TRUE(skeleton.ok()) << skeleton.status();
  auto motion = importer.Import(request);
  ASSERT_TRUE(motion.ok()) << motion.status();
  EXPECT_EQ(motion->num_frames(), skeleton->num_frames - 10);
  EXPECT_EQ(skeleton->fps, 60.0);
}

// Median angle (degrees) per modelled joint between the local rotations of
// the same take imported from two rigs, at 60 fps, after the time shift
// (within +-0.5 s) that aligns them best: the exports do not start at the
// same instant (and the Daz files lose their first frames).
at::Tensor MedianLocalDifference(const BodyMotion& x, const BodyMotion& y) {
  auto a = ResampleToFps(x, 60.0), b = ResampleToFps(y, 60.0);
  EXPECT_TRUE(a.ok() && b.ok());
  const at::Tensor ra = geometry::SixDToMatrix(a->rotations.to(at::kDouble));
  const at::Tensor rb = geometry::SixDToMatrix(b->rotations.to(at::kDouble));
  at::Tensor best;
  double best_mean = 1e9;
  for (int64_t shift = -30; shift <= 30; ++shift) {
    const int64_t start_a = std::max<int64_t>(0, shift), start_b = std::max<int64_t>(0, -shift);
    const int64_t frames = std::min(ra.size(0) - start_a, rb.size(0) - start_b);
    if (frames < 30) continue;
    const at::Tensor rel = at::matmul(ra.narrow(0, start_a, frames).transpose(-1, -2), rb.narrow(0, start_b, frames));
    const at::Tensor angle = geometry::MatrixToAxisAngle(rel).norm(2, -1) * 180 / M_PI;  // [T, 20]
    const at::Tensor median = std::get<0>(angle.median(0));
    const double mean = median.mean().item<double>();
    if (mean < best_mean) {
      best_mean = mean;
      best = median;
    }
  }
  return best;
}

void PrintDifference(const char* what, const at::Tensor& median) {
  std::printf("%s: median local-rotation difference per joint (deg):\n", what);
  for (int64_t i = 0; i < body::kNumModelledJoints; ++i) {
    std::printf(" %s %.1f", std::string(body::SmplJointNames()[body::ModelledJoints()[i]]).c_str(),
                median[i].item<double>());
  }
  std::printf("\n");
}

// The same CMU take in different rigs must give nearly the same local
// rotations (twist included): MotionBuilder vs Daz (both T-pose rigs), and the
// iClone CC3 rig (bone-local frames, calibrated in its joint map) vs both.
TEST_F(RealDataTest, SameTakeInTwoRigsAgrees) {
  MP_SKIP_WITHOUT_SHARED_DATA(shared);
  ClipImporter importer(&maps_, &target_);
  auto import = [&](const char* file, const char* rig) {
    auto m = importer.Import({shared + "/mocap/" + file, MotionFormat::kAuto, rig, 0, ""});
    EXPECT_TRUE(m.ok()) << m.status();
    return *std::move(m);
  };
  const BodyMotion mb = import("cmu_mb/02_01.bvh.gz", "cmu_mb");
  const BodyMotion daz = import("cmu_daz2/02_01.bvh.gz", "cmu_daz2");
  const BodyMotion cc = import("cmu_iclone_cc/02_01.bvh.gz", "cmu_iclone_cc");
  const at::Tensor mb_daz = MedianLocalDifference(mb, daz);
  const at::Tensor mb_cc = MedianLocalDifference(mb, cc);
  PrintDifference("02_01 cmu_mb vs cmu_daz2", mb_daz);
  PrintDifference("02_01 cmu_mb vs cmu_iclone_cc", mb_cc);
  // Legs (hips, knees, ankles: modelled indices 1, 2, 4, 5, 7, 8) agree
  // closely; spine, collars and shoulders differ by the rigs' anatomy (where
  // each puts its spine joints and shoulders), so the mean bound is looser.
  const at::Tensor legs = at::tensor({1, 2, 4, 5, 7, 8}, at::kLong);
  EXPECT_LT(mb_cc.index_select(0, legs).max().item<double>(), 30.0);
  EXPECT_LT(mb_cc.mean().item<double>(), 25.0);
  EXPECT_LT(mb_daz.mean().item<double>(), 25.0);
  for (const char* take : {"02_02", "03_01", "06_01"}) {
    const at::Tensor d =
        MedianLocalDifference(import((std::string("cmu_daz2/") + take + ".bvh.gz").c_str(), "cmu_daz2"),
                              import((std::string("cmu_iclone_cc/") + take + ".bvh.gz").c_str(), "cmu_iclone_cc"));
    PrintDifference((std::string(take) + " cmu_daz2 vs cmu_iclone_cc").c_str(), d);
    EXPECT_LT(d.index_select(0, legs).max().item<double>(), 15.0);
    EXPECT_LT(d.mean().item<double>(), 25.0);
  }
}

// --suggest-map on each shipped rig gives the shipped map back, apart from
// the choices listed here (docs/motion_data.md says why).
TEST_F(RealDataTest, SuggestedMapsReproduceTheShippedOnes) {
  MP_SKIP_WITHOUT_SHARED_DATA(shared);
  struct Rig {
    const char* file;
    const char* rig;
    std::vector<std::string> differs;  // SMPL joints where the shipped map chose otherwise
  };
  const std::vector<Rig> rigs = {
      {"cmu_mb/02_01.bvh.gz", "cmu_mb", {}},
      {"cmu_daz/60_01.bvh.gz", "cmu_daz", {}},
      {"cmu_iclone_cc/01_08.bvh.gz", "cmu_iclone_cc", {}},
      {"hdm05/amc/HDM_bd_lieDownFloor_001_120.amc.gz", "hdm05", {}},
      {"cmu_asf/amc/03_03.amc.gz", "cmu_asf", {}},
      {"reactidle/002_genuine.bvh.gz", "reactidle", {}},
  };
  SkeletonMotionReader reader;
  for (const Rig& r : rigs) {
    SCOPED_TRACE(r.file);
    auto skeleton = reader.Read(shared + "/mocap/" + r.file);
    ASSERT_TRUE(skeleton.ok()) << skeleton.status();
    auto suggestion = SuggestJointMap(*skeleton);
    ASSERT_TRUE(suggestion.ok()) << suggestion.status();
    auto shipped = maps_.Find(r.rig);
    ASSERT_TRUE(shipped.ok()) << shipped.status();
    for (int64_t k = 0; k < body::kSmplNumJoints; ++k) {
      const std::string name(body::SmplJointNames()[k]);
      const std::string got = suggestion->joints[k] ? suggestion->joints[k]->source : "";
      if (std::find(r.differs.begin(), r.differs.end(), name) != r.differs.end()) {
        EXPECT_NE(got, (*shipped)->joints[k]) << name << ": listed as a difference but now agrees";
        continue;
      }
      EXPECT_EQ(got, (*shipped)->joints[k]) << name;
    }
    EXPECT_EQ(suggestion->ignore_joint_translations, (*shipped)->ignore_joint_translations);
    std::printf("%s: sides from the %s, %zu unplaced\n", r.file, suggestion->sides_from.c_str(),
                suggestion->unplaced.size());
  }
}

}  // namespace
}  // namespace motionprior::motion
