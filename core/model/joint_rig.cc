#include "core/model/joint_rig.h"

#include <ATen/ATen.h>

#include <algorithm>
#include <cmath>

namespace motionprior::model {
namespace {

using Matrix3 = std::array<double, 9>;  // Row-major.
using Vector3 = std::array<double, 3>;

// The rotation of a 6D vector (its two columns, Gram-Schmidt), as
// geometry::SixDToMatrix computes it.
Matrix3 SixDToMatrix(const float* six_d) {
  Vector3 a1 = {six_d[0], six_d[1], six_d[2]}, a2 = {six_d[3], six_d[4], six_d[5]};
  const double n1 = std::max(std::sqrt(a1[0] * a1[0] + a1[1] * a1[1] + a1[2] * a1[2]), 1e-12);
  const Vector3 b1 = {a1[0] / n1, a1[1] / n1, a1[2] / n1};
  const double dot = b1[0] * a2[0] + b1[1] * a2[1] + b1[2] * a2[2];
  const Vector3 u2 = {a2[0] - dot * b1[0], a2[1] - dot * b1[1], a2[2] - dot * b1[2]};
  const double n2 = std::max(std::sqrt(u2[0] * u2[0] + u2[1] * u2[1] + u2[2] * u2[2]), 1e-12);
  const Vector3 b2 = {u2[0] / n2, u2[1] / n2, u2[2] / n2};
  const Vector3 b3 = {b1[1] * b2[2] - b1[2] * b2[1], b1[2] * b2[0] - b1[0] * b2[2], b1[0] * b2[1] - b1[1] * b2[0]};
  return {b1[0], b2[0], b3[0], b1[1], b2[1], b3[1], b1[2], b2[2], b3[2]};
}

Matrix3 Multiply(const Matrix3& a, const Matrix3& b) {
  Matrix3 c{};
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) {
      for (int col = 0; col < 3; ++col) c[r * 3 + col] += a[r * 3 + k] * b[k * 3 + col];
    }
  }
  return c;
}

}  // namespace

JointRig JointRig::FromBodyModel(const body::BodyModel& body) {
  const body::BodyModelData& d = body.data();  // float64
  JointRig rig;
  const at::Tensor regressor = d.j_regressor.narrow(0, 0, kJoints);             // [22, V]
  const at::Tensor rest = at::matmul(regressor, d.v_template).contiguous();     // [22, 3]
  std::copy(rest.data_ptr<double>(), rest.data_ptr<double>() + kJoints * 3, rig.rest_template_.begin());
  rig.num_betas_ = body.num_betas();
  if (rig.num_betas_ > 0) {
    const at::Tensor dirs =
        at::matmul(regressor, d.shapedirs.reshape({body.num_vertices(), 3 * rig.num_betas_})).contiguous();
    rig.shape_dirs_.assign(dirs.data_ptr<double>(), dirs.data_ptr<double>() + dirs.numel());  // [22, 3 * S]
  }
  for (int64_t j = 0; j < kJoints; ++j) rig.parents_[j] = d.parents[j];
  rig.modelled_slot_.fill(-1);
  const auto& modelled = body::ModelledJoints();
  for (int64_t slot = 0; slot < static_cast<int64_t>(modelled.size()); ++slot) {
    if (modelled[slot] < kJoints) rig.modelled_slot_[modelled[slot]] = slot;
  }
  return rig;
}

at::Tensor JointRig::PosedJoints(const at::Tensor& betas, const at::Tensor& rotations,
                                 const at::Tensor& translation) const {
  TORCH_CHECK_VALUE(rotations.dim() == 3 && rotations.size(1) == body::kNumModelledJoints && rotations.size(2) == 6,
                    "rotations must be [n, 20, 6], got ", rotations.sizes());
  const int64_t frames = rotations.size(0);
  TORCH_CHECK_VALUE(translation.dim() == 2 && translation.size(0) == frames && translation.size(1) == 3,
                    "translation must be [", frames, ", 3], got ", translation.sizes());
  TORCH_CHECK_VALUE(betas.dim() == 1, "betas must be [S], got ", betas.sizes());

  // Rest joints of this body: J(beta) = J_template + dirs beta.
  const at::Tensor beta = betas.to(at::kDouble).contiguous();
  const int64_t s = std::min<int64_t>(beta.size(0), num_betas_);
  std::array<double, kJoints * 3> rest = rest_template_;
  for (int64_t i = 0; i < kJoints * 3; ++i) {
    for (int64_t k = 0; k < s; ++k) rest[i] += shape_dirs_[i * num_betas_ + k] * beta.data_ptr<double>()[k];
  }

  const at::Tensor r = rotations.to(at::kFloat).contiguous();
  const at::Tensor g = translation.to(at::kDouble).contiguous();
  at::Tensor out = at::empty({frames, kJoints, 3}, at::kFloat);
  const float* r_data = r.data_ptr<float>();
  const double* g_data = g.data_ptr<double>();
  float* out_data = out.data_ptr<float>();
  constexpr Matrix3 kIdentity = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::array<Matrix3, kJoints> world;  // world_from_joint rotations
  std::array<Vector3, kJoints> posed;
  for (int64_t f = 0; f < frames; ++f) {
    const float* frame_rotations = r_data + f * body::kNumModelledJoints * 6;
    for (int64_t j = 0; j < kJoints; ++j) {
      const Matrix3 local = modelled_slot_[j] < 0 ? kIdentity : SixDToMatrix(frame_rotations + modelled_slot_[j] * 6);
      const int64_t p = parents_[j];
      if (p < 0) {
        world[j] = local;
        for (int a = 0; a < 3; ++a) posed[j][a] = rest[j * 3 + a] + g_data[f * 3 + a];
        continue;
      }
      // posed_j = posed_p + world_p (J_j - J_p): the bone turns with its parent.
      world[j] = Multiply(world[p], local);
      for (int a = 0; a < 3; ++a) {
        double v = posed[p][a];
        for (int c = 0; c < 3; ++c) v += world[p][a * 3 + c] * (rest[j * 3 + c] - rest[p * 3 + c]);
        posed[j][a] = v;
      }
    }
    for (int64_t j = 0; j < kJoints; ++j) {
      for (int a = 0; a < 3; ++a) out_data[(f * kJoints + j) * 3 + a] = static_cast<float>(posed[j][a]);
    }
  }
  return out;
}

}  // namespace motionprior::model
