// File: open_body_builder.h
//
// Builds motionprior's open default body model from the CC0 MakeHuman data
// (../shared/data/body), in the SMPL layout:
//  1. load the hm08 body mesh, the game_engine weights merged onto the SMPL
//     24-joint tree and symmetrized, and the joint-helper cubes (source_data.h);
//  2. draw adult bodies over the macro modifiers (macro_shape.h) with a seeded
//     generator; per body: joints from the cubes, re-pose A -> T (t_pose.h),
//     mirror-symmetrize, keep it when its stature lies in range;
//  3. optionally reduce the mesh (on the mean body; mesh_reduction.h);
//  4. PCA of the bodies -> v_template (mean) and shapedirs (one std per beta);
//  5. fit a J_regressor that reproduces the cube joints (joint_regressor.h).
// Metres, Y up, face +Z, left +X; zero pose = T-pose; posedirs zero. The same
// options give the same numbers.
#ifndef MOTIONPRIOR_CORE_BODY_MAKEHUMAN_OPEN_BODY_BUILDER_H_
#define MOTIONPRIOR_CORE_BODY_MAKEHUMAN_OPEN_BODY_BUILDER_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/body/makehuman/joint_regressor.h"

namespace motionprior::body::makehuman {

struct Range {
  double lo = 0.0;
  double hi = 1.0;
};

struct OpenBodyOptions {
  // Folder with makehuman/, mpfb2/ and derived/.
  std::string body_dir = "../shared/data/body";
  // Accepted shape samples (bodies) for the PCA.
  int num_samples = 400;
  // Shape components kept (>= 10).
  int num_betas = 16;
  // Seed of the sampler (a rebuild with the same seed gives the same model).
  uint64_t seed = 20240626;
  // Macro modifier ranges, sampled uniformly (MakeHuman's [0, 1] scales).
  Range gender{0.0, 1.0};
  Range age{0.5, 1.0};  // young adult (25 y) .. old (90 y)
  Range muscle{0.0, 1.0};
  Range weight{0.0, 1.0};
  Range height{0.0, 1.0};
  Range proportions{0.0, 1.0};
  // Bodies outside this stature range (metres, soles to crown, T-pose) are
  // drawn again.
  Range stature_m{1.45, 2.05};
  // Mesh reduction target (vertices); 0 keeps the full 13,380-vertex body.
  int target_vertices = 7000;
  JointRegressorOptions regressor;
  absl::Status Validate() const;
};

struct OpenBodySummary {
  int64_t samples_drawn = 0;
  int64_t samples_rejected = 0;  // stature out of range
  double sample_stature_min_m = 0, sample_stature_mean_m = 0, sample_stature_max_m = 0;
  int64_t full_vertices = 0, full_faces = 0;
  int64_t vertices = 0, faces = 0;
  int64_t boundary_edges = 0;
  double reduction_chamfer_mm = 0.0;  // symmetric mean surface distance full <-> reduced (mean body)
  double reduction_max_mm = 0.0;      // largest surface-sample distance either way
  std::vector<double> variance_explained;  // per component, fraction of the total sample variance
  double mean_stature_m = 0.0;
  double stature_beta1_m[3] = {0, 0, 0};  // stature at beta_1 = -2, 0, +2
  double mean_upper_arm_elevation_deg[2] = {0, 0};  // left, right; 0 = horizontal
  double a_pose_upper_arm_elevation_deg = 0.0;      // of the base mesh, before re-posing
  double source_weight_asymmetry = 0.0;
  JointRegressorFit regressor;  // (regressor matrix dropped; errors only)
  double seconds = 0.0;
  std::string BriefReport() const;
};

struct OpenBodyBuild {
  BodyModelData data;
  OpenBodySummary summary;
};

absl::StatusOr<OpenBodyBuild> BuildOpenBodyModel(const OpenBodyOptions& options);

}  // namespace motionprior::body::makehuman

#endif  // MOTIONPRIOR_CORE_BODY_MAKEHUMAN_OPEN_BODY_BUILDER_H_
