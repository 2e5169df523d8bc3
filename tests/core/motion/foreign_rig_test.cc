// A rig nobody here has, end to end (issue 19): a held-out dance from the
// shared data, re-expressed through the rig the issue describes (a root on
// the floor metres beside the hips, every bone along its parent's X axis so
// the zero pose is a straight line, ZXY channels and six channels on every
// joint, centimetres, no spine2), imported with the joint map that
// --suggest-map proposes, no hand-written map. The result must be the same
// motion as the familiar rig's import, and the shipped prior must
// reconstruct it as well as it reconstructs that one. Skips without the
// shared data.
#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>
#include <tuple>

#include "core/body/body_model.h"
#include "core/model/prior_runtime.h"
#include "core/motion/bvh_import.h"
#include "core/motion/clip_importer.h"
#include "core/motion/joint_map.h"
#include "core/motion/joint_map_suggestion.h"
#include "core/motion/resample.h"
#include "core/motion/retarget.h"
#include "tests/core/motion/synthetic_rig.h"
#include "tests/support/test_support.h"

namespace motionprior::motion {
namespace {

const std::string kRoot = MOTIONPRIOR_SOURCE_DIR;

at::Tensor BodyJoints(const body::BodyModel& model, const BodyMotion& m) {
  auto posed = model.Pose(m.betas.unsqueeze(0), ModelledToSmplRotations(m.rotations).unsqueeze(0),
                          m.translation.unsqueeze(0), {.compute_vertices = false});
  EXPECT_TRUE(posed.ok()) << posed.status();
  return posed->joints[0].narrow(1, 0, body::kSmplNumBodyJoints);
}

// Encode (refined as Encode's callers do by default) and Decode at the
// motion's own timestamps: the MPJPE of the encoder alone and refined (mm).
std::pair<double, double> Reconstruction(const model::MotionPriorRuntime& runtime, const BodyMotion& m) {
  model::EncodeReport report;
  auto latents = runtime.Encode(m, {.refine_iterations = 25}, &report);
  EXPECT_TRUE(latents.ok()) << latents.status();
  return {report.mpjpe_before_mm, report.mpjpe_after_mm};
}

struct ForeignImport {
  double mean_mm = 0, max_mm = 0;     // joints about the pelvis, against the familiar import
  double familiar_encoder = 0, familiar_refined = 0;  // the prior's MPJPE (mm)
  double foreign_encoder = 0, foreign_refined = 0;
  RetargetSummary summary;
};

// The issue's rig, with or without a T-pose first frame that the map (the
// suggestion plus one line, "tpose_frame": 0) calibrates on.
ForeignImport ThroughTheIssuesRig(const std::string& shared, bool tpose_first_frame) {
  ForeignImport out;
  auto model = body::BodyModel::Load(kRoot + "/models/open_body.npz");
  auto maps = JointMapLibrary::Load(DefaultJointMapDir());
  EXPECT_TRUE(model.ok() && maps.ok());
  if (!model.ok() || !maps.ok()) return out;
  auto target = RetargetTarget::FromBodyModel(*model);
  EXPECT_TRUE(target.ok()) << target.status();

  // The familiar import: CMU subject 5 (a validation subject), 4 s at 30 fps.
  ClipImporter importer(&*maps, &*target);
  auto familiar = importer.Import({shared + "/mocap/cmu_iclone_cc/05_02.bvh.gz", MotionFormat::kAuto,
                                   "cmu_iclone_cc", 0.0, ""});
  EXPECT_TRUE(familiar.ok()) << familiar.status();
  if (!familiar.ok()) return out;
  auto resampled = ResampleToFps(*familiar, 30.0);
  EXPECT_TRUE(resampled.ok()) << resampled.status();
  BodyMotion truth = *resampled;
  const int64_t frames = 120;
  truth.rotations = truth.rotations.narrow(0, 60, frames).contiguous();
  truth.translation = truth.translation.narrow(0, 60, frames).contiguous();
  truth.timestamps = (truth.timestamps.narrow(0, 60, frames) - truth.timestamps[60]).contiguous();

  synthetic::SyntheticRig rig;
  rig.frames = synthetic::RigFrames::kBonesAlongX;
  rig.units_per_metre = 100.0;
  rig.channel_order = "ZXY";
  rig.floor_root = true;
  rig.position_channels_everywhere = true;
  rig.missing = {"spine2"};
  rig.tpose_first_frame = tpose_first_frame;
  truth = synthetic::HoldAtRest(truth, rig.missing);  // the rig cannot carry spine2's turn
  auto skeleton = ParseBvh(synthetic::SyntheticRigBvh(truth, *model, rig), "issue19_rig.bvh");
  EXPECT_TRUE(skeleton.ok()) << skeleton.status();
  if (!skeleton.ok()) return out;
  auto suggestion = SuggestJointMap(*skeleton);
  EXPECT_TRUE(suggestion.ok()) << suggestion.status();
  if (!suggestion.ok()) return out;
  auto map = ParseJointMap(suggestion->ToJson("issue19_rig"), "suggested.json");
  EXPECT_TRUE(map.ok()) << map.status();
  if (!map.ok()) return out;
  if (tpose_first_frame) {
    map->tpose_frame = 0;
    map->trim_start_frames = 1;
  }
  auto foreign = Retarget(*skeleton, *map, *target, {}, &out.summary);
  EXPECT_TRUE(foreign.ok()) << foreign.status();
  if (!foreign.ok()) return out;

  const at::Tensor a = BodyJoints(*model, truth), b = BodyJoints(*model, *foreign);
  const at::Tensor error = ((a - a.narrow(1, 0, 1)) - (b - b.narrow(1, 0, 1))).norm(2, -1) * 1000.0;
  out.mean_mm = error.mean().item<double>();
  out.max_mm = error.max().item<double>();
  auto runtime = model::MotionPriorRuntime::Load(
      {.checkpoint = kRoot + "/models/prior.ckpt", .body_model = kRoot + "/models/open_body.npz"});
  EXPECT_TRUE(runtime.ok()) << runtime.status();
  if (!runtime.ok()) return out;
  std::tie(out.familiar_encoder, out.familiar_refined) = Reconstruction(**runtime, truth);
  std::tie(out.foreign_encoder, out.foreign_refined) = Reconstruction(**runtime, *foreign);
  std::cout << out.summary.BriefReport() << "\njoints about the pelvis against the familiar import: mean "
            << out.mean_mm << " mm, max " << out.max_mm << " mm; the prior's MPJPE encoder / refined: familiar "
            << out.familiar_encoder << " / " << out.familiar_refined << " mm, foreign " << out.foreign_encoder
            << " / " << out.foreign_refined << " mm\n";
  return out;
}

// The prior sees the same motion: within 10 % (+ 5 mm) of the familiar rig.
void ExpectTheSameReconstruction(const ForeignImport& f) {
  EXPECT_LT(std::abs(f.foreign_encoder - f.familiar_encoder), 0.1 * f.familiar_encoder + 5.0);
  EXPECT_LT(std::abs(f.foreign_refined - f.familiar_refined), 0.1 * f.familiar_refined + 5.0);
}

// Reconstructed no worse than the familiar rig's import (a motion a few
// centimetres different may be easier or harder for the prior).
void ExpectNoWorseReconstruction(const ForeignImport& f) {
  EXPECT_LT(f.foreign_encoder, 1.1 * f.familiar_encoder + 5.0);
  EXPECT_LT(f.foreign_refined, 1.1 * f.familiar_refined + 5.0);
}

TEST(ForeignRigTest, WithATPoseFrameTheSuggestedMapGivesTheFamiliarMotion) {
  MP_SKIP_WITHOUT_SHARED_DATA(shared);
  const ForeignImport f = ThroughTheIssuesRig(shared, /*tpose_first_frame=*/true);
  EXPECT_LT(f.mean_mm, 10.0);  // the betas are fitted to the file's bones: millimetres of shape
  EXPECT_NEAR(f.summary.translation_scale, 1.0, 0.02);
  EXPECT_TRUE(f.summary.warnings.empty()) << f.summary.BriefReport();
  ExpectTheSameReconstruction(f);
}

// From the straight-line zero pose alone the back's pitch against the pelvis
// is a guess (the chest's direction, which SMPL's T-pose curves away from):
// the pose differs by centimetres, yet the prior reconstructs it as well.
TEST(ForeignRigTest, FromAStraightLineZeroPoseThePriorReconstructsItAsWell) {
  MP_SKIP_WITHOUT_SHARED_DATA(shared);
  const ForeignImport f = ThroughTheIssuesRig(shared, /*tpose_first_frame=*/false);
  EXPECT_LT(f.mean_mm, 60.0);
  EXPECT_NEAR(f.summary.translation_scale, 1.0, 0.02);
  ExpectNoWorseReconstruction(f);
}

}  // namespace
}  // namespace motionprior::motion
