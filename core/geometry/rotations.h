// File: rotations.h
//
// Batched, differentiable conversions among rotation representations, on
// at::Tensor of float or double, any leading batch shape [...].
//
// Conventions (stated once, used everywhere in motionprior):
// - Rotation matrices act on column vectors: v' = R v. Right-handed frames.
// - Quaternions are (w, x, y, z), Hamilton product, unit norm. q and -q are the
//   same rotation; functions returning quaternions pick w >= 0.
// - Axis-angle is the rotation vector a = angle * axis (radians).
// - The 6D representation (Zhou et al. 2019) is the first two COLUMNS of R,
//   stacked: (R00, R10, R20, R01, R11, R21). SixDToMatrix recovers a rotation by
//   Gram-Schmidt, so any 6D vector with independent halves maps to a rotation.
// - Euler angles follow BVH: for order "ZXY" the matrix is Rz * Rx * Ry
//   (intrinsic rotations, first letter outermost).
//
// All functions are smooth where the representation is (e.g. axis-angle at 0
// has finite gradients), so they can sit inside losses.
#ifndef MOTIONPRIOR_CORE_GEOMETRY_ROTATIONS_H_
#define MOTIONPRIOR_CORE_GEOMETRY_ROTATIONS_H_

#include "absl/strings/string_view.h"
#include <ATen/core/Tensor.h>

#include <string_view>

namespace motionprior::geometry {

// [..., 3] -> [..., 3, 3] (Rodrigues' formula).
at::Tensor AxisAngleToMatrix(const at::Tensor& axis_angle);
// [..., 3, 3] -> [..., 3]; angles in [0, pi].
at::Tensor MatrixToAxisAngle(const at::Tensor& matrix);

// [..., 4] -> [..., 3, 3]; the quaternion is normalized first.
at::Tensor QuaternionToMatrix(const at::Tensor& quaternion);
// [..., 3, 3] -> [..., 4] with w >= 0 (Shepperd's method, stable for all R).
at::Tensor MatrixToQuaternion(const at::Tensor& matrix);

// [..., 3] -> [..., 4].
at::Tensor AxisAngleToQuaternion(const at::Tensor& axis_angle);
// [..., 4] -> [..., 3]; the shorter of the two equivalent rotations.
at::Tensor QuaternionToAxisAngle(const at::Tensor& quaternion);

// Hamilton product a * b, [..., 4] x [..., 4] -> [..., 4] (broadcasting).
at::Tensor QuaternionMultiply(const at::Tensor& a, const at::Tensor& b);

// [..., 3, 3] -> [..., 6]: the first two columns.
at::Tensor MatrixToSixD(const at::Tensor& matrix);
// [..., 6] -> [..., 3, 3] by Gram-Schmidt on the two columns.
at::Tensor SixDToMatrix(const at::Tensor& six_d);

// Spherical linear interpolation between unit quaternions q0 and q1 ([..., 4])
// at fractions t ([...], broadcast against the batch shape; 0 gives q0 and 1
// gives q1). Takes the shorter arc; falls back to normalized lerp when the two
// are nearly equal.
at::Tensor Slerp(const at::Tensor& q0, const at::Tensor& q1, const at::Tensor& t);

// Rotation about one axis: angle [...] in radians, axis 'X', 'Y' or 'Z'.
at::Tensor AxisRotationMatrix(const at::Tensor& angle, char axis);
// Euler angles [..., k] in radians, applied in `order` (k letters from XYZ,
// e.g. "ZXY"): R = R_order[0](a0) * R_order[1](a1) * ... .
at::Tensor EulerToMatrix(const at::Tensor& angles, absl::string_view order);
// The inverse of EulerToMatrix for a three-letter order with distinct axes
// (e.g. "ZXY"); [..., 3, 3] -> [..., 3]. Used by the BVH exporter.
at::Tensor MatrixToEuler(const at::Tensor& matrix, absl::string_view order);

}  // namespace motionprior::geometry

#endif  // MOTIONPRIOR_CORE_GEOMETRY_ROTATIONS_H_
