#include "tests/support/body_fixtures.h"

#include <ATen/ATen.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <vector>

#include "core/body/smpl_skeleton.h"

namespace motionprior::testing {

body::BodyModelData MakeBoxBodyModelData(const BoxModelOptions& options) {
  // Rest joint positions of a T-posed body (metres, Y up, left at +X).
  static const double kJoints[24][3] = {
      {0.0, 0.90, 0.0},    {0.09, 0.82, 0.0},   {-0.09, 0.82, 0.0},  {0.0, 1.00, 0.0},   {0.10, 0.47, 0.0},
      {-0.10, 0.47, 0.0},  {0.0, 1.12, 0.0},    {0.10, 0.08, 0.0},   {-0.10, 0.08, 0.0}, {0.0, 1.25, 0.0},
      {0.10, 0.02, 0.12},  {-0.10, 0.02, 0.12}, {0.0, 1.45, 0.0},    {0.08, 1.38, 0.0},  {-0.08, 1.38, 0.0},
      {0.0, 1.58, 0.0},    {0.18, 1.40, 0.0},   {-0.18, 1.40, 0.0},  {0.45, 1.40, 0.0},  {-0.45, 1.40, 0.0},
      {0.70, 1.40, 0.0},   {-0.70, 1.40, 0.0},  {0.80, 1.40, 0.0},   {-0.80, 1.40, 0.0}};
  const int64_t num_joints = body::kSmplNumJoints;
  const int64_t num_vertices = num_joints * 8;
  const double half = 0.03;
  at::Tensor v = at::zeros({num_vertices, 3}, at::kDouble);
  at::Tensor weights = at::zeros({num_vertices, num_joints}, at::kDouble);
  at::Tensor regressor = at::zeros({num_joints, num_vertices}, at::kDouble);
  std::vector<int64_t> faces;
  // Unit cube corners (bit i of the corner index is the sign of axis i) and
  // its 12 outward-facing triangles.
  static const int kCubeFaces[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  const auto& parents = body::SmplParents();
  for (int64_t j = 0; j < num_joints; ++j) {
    for (int c = 0; c < 8; ++c) {
      const int64_t i = j * 8 + c;
      for (int a = 0; a < 3; ++a) v[i][a] = kJoints[j][a] + ((c >> a) & 1 ? half : -half);
      const bool blended = options.blend_weights && parents[j] >= 0 && c == 7;
      if (blended) {
        weights[i][j] = 0.7;
        weights[i][parents[j]] = 0.3;
      } else {
        weights[i][j] = 1.0;
      }
      regressor[j][i] = 1.0 / 8.0;
    }
    for (const auto& f : kCubeFaces) {
      for (int k = 0; k < 3; ++k) faces.push_back(j * 8 + f[k]);
    }
  }
  body::BodyModelData data;
  data.v_template = v;
  // Smooth, deterministic shape directions: scale about the pelvis, widen,
  // lengthen the limbs, shift forward.
  at::Tensor shapedirs = at::zeros({num_vertices, 3, options.num_betas}, at::kDouble);
  for (int k = 0; k < options.num_betas; ++k) {
    const at::Tensor centred = v - at::tensor({0.0, 0.9, 0.0}, at::kDouble);
    switch (k % 4) {
      case 0: shapedirs.select(2, k).copy_(0.05 * centred); break;
      case 1: shapedirs.select(2, k).select(1, 0).copy_(0.04 * centred.select(1, 0)); break;
      case 2: shapedirs.select(2, k).select(1, 1).copy_(0.03 * centred.select(1, 1)); break;
      default: shapedirs.select(2, k).select(1, 2).fill_(0.01 * (k + 1)); break;
    }
  }
  data.shapedirs = shapedirs;
  if (options.with_posedirs) {
    at::Tensor posedirs = at::zeros({num_vertices, 3, 9 * (num_joints - 1)}, at::kDouble);
    // Each box bulges along its own axis when its joint rotates: a real,
    // deterministic corrective.
    for (int64_t j = 1; j < num_joints; ++j) {
      for (int c = 0; c < 8; ++c) posedirs[j * 8 + c][1][9 * (j - 1)] = 0.01 * ((c & 1) ? 1.0 : -1.0);
    }
    data.posedirs = posedirs;
  }
  data.j_regressor = regressor;
  data.weights = weights;
  data.faces = at::tensor(faces, at::kLong).view({-1, 3});
  data.parents = parents;
  return data;
}

std::string ModelsDir() { return MOTIONPRIOR_MODELS_DIR; }

const body::BodyModel& OpenBodyModel() {
  static const body::BodyModel* model = [] {
    absl::StatusOr<body::BodyModel> loaded = body::BodyModel::Load(ModelsDir() + "/open_body.npz");
    if (!loaded.ok()) {
      ADD_FAILURE() << loaded.status();
      std::abort();
    }
    return new body::BodyModel(std::move(*loaded));
  }();
  return *model;
}

}  // namespace motionprior::testing
