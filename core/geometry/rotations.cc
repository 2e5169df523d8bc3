#include "core/geometry/rotations.h"

#include "absl/strings/string_view.h"
#include <ATen/ATen.h>
#include <c10/util/Exception.h>

namespace motionprior::geometry {
namespace {

// Below this angle (radians) the Taylor expansions replace sin(x)/x etc.
constexpr double kSmallAngle = 1e-4;

at::Tensor Skew(const at::Tensor& v) {
  const std::vector<at::Tensor> c = v.unbind(-1);
  const at::Tensor &x = c[0], &y = c[1], &z = c[2];
  const at::Tensor o = at::zeros_like(x);
  return at::stack({o, -z, y, z, o, -x, -y, x, o}, -1).unflatten(-1, {3, 3});
}

int AxisIndex(char axis) {
  switch (axis) {
    case 'X': case 'x': return 0;
    case 'Y': case 'y': return 1;
    case 'Z': case 'z': return 2;
    default: break;
  }
  TORCH_CHECK_VALUE(false, "rotation axis must be X, Y or Z, got '", axis, "'");
}

}  // namespace

at::Tensor AxisAngleToMatrix(const at::Tensor& axis_angle) {
  TORCH_CHECK_VALUE(axis_angle.size(-1) == 3, "axis-angle must be [..., 3], got ", axis_angle.sizes());
  const at::Tensor theta2 = (axis_angle * axis_angle).sum(-1, /*keepdim=*/true).unsqueeze(-1);
  const at::Tensor small = theta2 < kSmallAngle * kSmallAngle;
  // sqrt of a safe value: the gradient of sqrt at 0 would be infinite even in
  // the branch that where() discards.
  const at::Tensor theta2_safe = at::where(small, at::ones_like(theta2), theta2);
  const at::Tensor theta = theta2_safe.sqrt();
  const at::Tensor a = at::where(small, 1.0 - theta2 / 6.0, theta.sin() / theta);
  const at::Tensor b = at::where(small, 0.5 - theta2 / 24.0, (1.0 - theta.cos()) / theta2_safe);
  const at::Tensor k = Skew(axis_angle);
  const at::Tensor eye = at::eye(3, axis_angle.options()).expand_as(k);
  return eye + a * k + b * at::matmul(k, k);
}

at::Tensor QuaternionToMatrix(const at::Tensor& quaternion) {
  TORCH_CHECK_VALUE(quaternion.size(-1) == 4, "quaternion must be [..., 4], got ", quaternion.sizes());
  const at::Tensor q = quaternion / quaternion.norm(2, -1, /*keepdim=*/true);
  const std::vector<at::Tensor> c = q.unbind(-1);
  const at::Tensor &w = c[0], &x = c[1], &y = c[2], &z = c[3];
  return at::stack({1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                    2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                    2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)},
                   -1)
      .unflatten(-1, {3, 3});
}

at::Tensor MatrixToQuaternion(const at::Tensor& matrix) {
  TORCH_CHECK_VALUE(matrix.dim() >= 2 && matrix.size(-1) == 3 && matrix.size(-2) == 3,
                    "rotation matrix must be [..., 3, 3], got ", matrix.sizes());
  // unbind: one gradient the input's size in the backward, not one per element taken.
  const std::vector<at::Tensor> m = matrix.flatten(-2).unbind(-1);
  const at::Tensor &m00 = m[0], &m01 = m[1], &m02 = m[2];
  const at::Tensor &m10 = m[3], &m11 = m[4], &m12 = m[5];
  const at::Tensor &m20 = m[6], &m21 = m[7], &m22 = m[8];
  // 4*w^2, 4*x^2, 4*y^2, 4*z^2 (up to rounding).
  const at::Tensor t = at::stack({1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22}, -1);
  // Four candidate quaternions, each exact when its own component is largest.
  const at::Tensor candidates = at::stack({at::stack({t.select(-1, 0), m21 - m12, m02 - m20, m10 - m01}, -1),
                                           at::stack({m21 - m12, t.select(-1, 1), m10 + m01, m02 + m20}, -1),
                                           at::stack({m02 - m20, m10 + m01, t.select(-1, 2), m21 + m12}, -1),
                                           at::stack({m10 - m01, m02 + m20, m21 + m12, t.select(-1, 3)}, -1)},
                                          -2);
  // Floor the divisor so unused candidates stay finite (and their gradients too).
  const at::Tensor denom = 2.0 * t.clamp_min(0.1).sqrt();
  const at::Tensor scaled = candidates / denom.unsqueeze(-1);
  const at::Tensor best = t.argmax(-1, /*keepdim=*/true);
  const at::Tensor index = best.unsqueeze(-1).expand_as(scaled.narrow(-2, 0, 1));
  at::Tensor q = scaled.gather(-2, index).squeeze(-2);
  q = q / q.norm(2, -1, /*keepdim=*/true);
  return at::where(q.select(-1, 0).unsqueeze(-1) < 0, -q, q);
}

at::Tensor AxisAngleToQuaternion(const at::Tensor& axis_angle) {
  TORCH_CHECK_VALUE(axis_angle.size(-1) == 3, "axis-angle must be [..., 3], got ", axis_angle.sizes());
  const at::Tensor theta2 = (axis_angle * axis_angle).sum(-1, /*keepdim=*/true);
  const at::Tensor small = theta2 < kSmallAngle * kSmallAngle;
  const at::Tensor theta = at::where(small, at::ones_like(theta2), theta2).sqrt();
  // sin(theta/2)/theta, with its Taylor series near 0.
  const at::Tensor s = at::where(small, 0.5 - theta2 / 48.0, (theta / 2).sin() / theta);
  const at::Tensor w = at::where(small, 1.0 - theta2 / 8.0, (theta / 2).cos());
  return at::cat({w, axis_angle * s}, -1);
}

at::Tensor QuaternionToAxisAngle(const at::Tensor& quaternion) {
  TORCH_CHECK_VALUE(quaternion.size(-1) == 4, "quaternion must be [..., 4], got ", quaternion.sizes());
  at::Tensor q = quaternion / quaternion.norm(2, -1, /*keepdim=*/true);
  q = at::where(q.select(-1, 0).unsqueeze(-1) < 0, -q, q);
  const at::Tensor w = q.narrow(-1, 0, 1);
  const at::Tensor v = q.narrow(-1, 1, 3);
  const at::Tensor s2 = (v * v).sum(-1, /*keepdim=*/true);
  const at::Tensor small = s2 < kSmallAngle * kSmallAngle;
  const at::Tensor s = at::where(small, at::ones_like(s2), s2).sqrt();
  // angle/sin(angle/2) = 2*atan2(s, w)/s; near s = 0 it tends to 2/w.
  const at::Tensor factor = at::where(small, 2.0 / w - 2.0 * s2 / (3.0 * w * w * w), 2.0 * at::atan2(s, w) / s);
  return v * factor;
}

at::Tensor MatrixToAxisAngle(const at::Tensor& matrix) {
  return QuaternionToAxisAngle(MatrixToQuaternion(matrix));
}

at::Tensor QuaternionMultiply(const at::Tensor& a, const at::Tensor& b) {
  TORCH_CHECK_VALUE(a.size(-1) == 4 && b.size(-1) == 4, "quaternions must be [..., 4], got ", a.sizes(), " and ",
                    b.sizes());
  const std::vector<at::Tensor> ca = a.unbind(-1), cb = b.unbind(-1);
  const at::Tensor &aw = ca[0], &ax = ca[1], &ay = ca[2], &az = ca[3];
  const at::Tensor &bw = cb[0], &bx = cb[1], &by = cb[2], &bz = cb[3];
  return at::stack({aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                    aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw},
                   -1);
}

at::Tensor MatrixToSixD(const at::Tensor& matrix) {
  TORCH_CHECK_VALUE(matrix.dim() >= 2 && matrix.size(-1) == 3 && matrix.size(-2) == 3,
                    "rotation matrix must be [..., 3, 3], got ", matrix.sizes());
  const std::vector<at::Tensor> columns = matrix.unbind(-1);
  return at::cat({columns[0], columns[1]}, -1);
}

at::Tensor SixDToMatrix(const at::Tensor& six_d) {
  TORCH_CHECK_VALUE(six_d.size(-1) == 6, "6D rotation must be [..., 6], got ", six_d.sizes());
  const std::vector<at::Tensor> halves = six_d.split(3, -1);  // Backward: one cat, not two zero-filled inputs.
  const at::Tensor &a1 = halves[0], &a2 = halves[1];
  // Clamped norms keep degenerate inputs (zero vectors) finite.
  const at::Tensor b1 = a1 / a1.norm(2, -1, true).clamp_min(1e-12);
  const at::Tensor u2 = a2 - (b1 * a2).sum(-1, true) * b1;
  const at::Tensor b2 = u2 / u2.norm(2, -1, true).clamp_min(1e-12);
  const at::Tensor b3 = at::cross(b1, b2, -1);
  return at::stack({b1, b2, b3}, -1);
}

at::Tensor Slerp(const at::Tensor& q0, const at::Tensor& q1, const at::Tensor& t) {
  TORCH_CHECK_VALUE(q0.size(-1) == 4 && q1.size(-1) == 4, "Slerp needs quaternions [..., 4]");
  const at::Tensor a = q0 / q0.norm(2, -1, true);
  at::Tensor b = q1 / q1.norm(2, -1, true);
  at::Tensor dot = (a * b).sum(-1, true);
  b = at::where(dot < 0, -b, b);  // Shorter arc.
  dot = dot.abs().clamp_max(1.0);
  const at::Tensor tt = t.unsqueeze(-1).to(a.scalar_type());
  const at::Tensor near = dot > 0.9995;
  const at::Tensor omega = at::where(near, at::ones_like(dot), dot).acos();
  const at::Tensor sin_omega = omega.sin();
  const at::Tensor wa = at::where(near, 1 - tt, ((1 - tt) * omega).sin() / sin_omega);
  const at::Tensor wb = at::where(near, tt, (tt * omega).sin() / sin_omega);
  const at::Tensor q = wa * a + wb * b;
  return q / q.norm(2, -1, true);
}

at::Tensor AxisRotationMatrix(const at::Tensor& angle, char axis) {
  const int i = AxisIndex(axis);
  const at::Tensor c = angle.cos(), s = angle.sin();
  const at::Tensor one = at::ones_like(angle), zero = at::zeros_like(angle);
  std::vector<at::Tensor> e;
  switch (i) {
    case 0: e = {one, zero, zero, zero, c, -s, zero, s, c}; break;
    case 1: e = {c, zero, s, zero, one, zero, -s, zero, c}; break;
    default: e = {c, -s, zero, s, c, zero, zero, zero, one}; break;
  }
  return at::stack(e, -1).unflatten(-1, {3, 3});
}

at::Tensor EulerToMatrix(const at::Tensor& angles, absl::string_view order) {
  TORCH_CHECK_VALUE(!order.empty() && angles.size(-1) == static_cast<int64_t>(order.size()),
                    "Euler angles [..., ", order.size(), "] expected for order '", std::string(order), "', got ",
                    angles.sizes());
  at::Tensor r = AxisRotationMatrix(angles.select(-1, 0), order[0]);
  for (size_t k = 1; k < order.size(); ++k) {
    r = at::matmul(r, AxisRotationMatrix(angles.select(-1, static_cast<int64_t>(k)), order[k]));
  }
  return r;
}

at::Tensor MatrixToEuler(const at::Tensor& matrix, absl::string_view order) {
  TORCH_CHECK_VALUE(order.size() == 3, "MatrixToEuler needs a three-letter order, got '", std::string(order), "'");
  const int i = AxisIndex(order[0]), j = AxisIndex(order[1]), k = AxisIndex(order[2]);
  TORCH_CHECK_VALUE(i != j && j != k && i != k, "MatrixToEuler needs three distinct axes, got '", std::string(order),
                    "'");
  // s = +1 for cyclic orders (XYZ, YZX, ZXY), -1 otherwise.
  const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  auto at_ij = [&](int r, int c) { return matrix.select(-2, r).select(-1, c); };
  const at::Tensor beta = (s * at_ij(i, k)).clamp(-1.0, 1.0).asin();
  // At gimbal lock (the middle angle at +-90 degrees) only alpha +- gamma is
  // defined and the entries the general formulas divide are ~0: take
  // gamma = 0, then R e_j = R_i(alpha) e_j gives alpha.
  const at::Tensor cos_beta = at::hypot(at_ij(i, i), at_ij(i, j));
  const at::Tensor locked = cos_beta < (matrix.scalar_type() == at::kDouble ? 1e-9 : 1e-6);
  const at::Tensor alpha =
      at::where(locked, at::atan2(s * at_ij(k, j), at_ij(j, j)), at::atan2(-s * at_ij(j, k), at_ij(k, k)));
  const at::Tensor gamma = at::where(locked, at::zeros_like(beta), at::atan2(-s * at_ij(i, j), at_ij(i, i)));
  return at::stack({alpha, beta, gamma}, -1);
}

}  // namespace motionprior::geometry
