#include "core/geometry/rotations.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

namespace motionprior::geometry {
namespace {

constexpr double kPi = 3.14159265358979323846;

at::Tensor RandomRotations(int64_t n) {
  torch::manual_seed(7);
  return AxisAngleToMatrix(torch::randn({n, 3}, torch::kDouble) * 1.5);
}

void ExpectClose(const at::Tensor& a, const at::Tensor& b, double tol) {
  ASSERT_EQ(a.sizes(), b.sizes());
  EXPECT_LT((a - b).abs().max().item<double>(), tol) << a << "\nvs\n" << b;
}

// Central finite differences of sum(f(x) * w) against autograd, in double.
void CheckGradient(const std::function<at::Tensor(const at::Tensor&)>& f, at::Tensor x, double tol = 1e-6) {
  x = x.to(torch::kDouble).detach().requires_grad_(true);
  const at::Tensor weights = torch::randn_like(f(x).detach());
  at::Tensor loss = (f(x) * weights).sum();
  const at::Tensor grad = torch::autograd::grad({loss}, {x})[0];
  const double h = 1e-6;
  at::Tensor flat = x.detach().clone().view(-1);
  for (int64_t i = 0; i < flat.numel(); ++i) {
    at::Tensor plus = flat.clone(), minus = flat.clone();
    plus[i] += h;
    minus[i] -= h;
    const double fd = ((f(plus.view_as(x)) * weights).sum().item<double>() -
                       (f(minus.view_as(x)) * weights).sum().item<double>()) /
                      (2 * h);
    EXPECT_NEAR(grad.view(-1)[i].item<double>(), fd, tol * std::max(1.0, std::abs(fd))) << "element " << i;
  }
}

TEST(RotationsTest, AxisAngleHandComputed) {
  // 90 degrees about Z maps X to Y.
  const at::Tensor r = AxisAngleToMatrix(torch::tensor({0.0, 0.0, kPi / 2}, torch::kDouble));
  ExpectClose(r, torch::tensor({0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0}, torch::kDouble).view({3, 3}), 1e-12);
  // Zero rotation is the identity, exactly.
  EXPECT_TRUE(torch::equal(AxisAngleToMatrix(torch::zeros({3}, torch::kDouble)), torch::eye(3, torch::kDouble)));
  // 180 degrees about X.
  const at::Tensor flip = AxisAngleToMatrix(torch::tensor({kPi, 0.0, 0.0}, torch::kDouble));
  ExpectClose(flip, torch::diag(torch::tensor({1.0, -1.0, -1.0}, torch::kDouble)), 1e-12);
}

TEST(RotationsTest, QuaternionHandComputed) {
  // q = (cos 45deg, 0, sin 45deg, 0): 90 degrees about Y maps Z to X.
  const double c = std::sqrt(0.5);
  const at::Tensor r = QuaternionToMatrix(torch::tensor({c, 0.0, c, 0.0}, torch::kDouble));
  ExpectClose(torch::matmul(r, torch::tensor({0.0, 0.0, 1.0}, torch::kDouble)),
              torch::tensor({1.0, 0.0, 0.0}, torch::kDouble), 1e-12);
  // Hamilton product: i * j = k.
  ExpectClose(QuaternionMultiply(torch::tensor({0.0, 1.0, 0.0, 0.0}, torch::kDouble),
                                 torch::tensor({0.0, 0.0, 1.0, 0.0}, torch::kDouble)),
              torch::tensor({0.0, 0.0, 0.0, 1.0}, torch::kDouble), 1e-12);
}

TEST(RotationsTest, RoundTripsAllRepresentations) {
  const at::Tensor r = RandomRotations(200);
  ExpectClose(AxisAngleToMatrix(MatrixToAxisAngle(r)), r, 1e-9);
  ExpectClose(QuaternionToMatrix(MatrixToQuaternion(r)), r, 1e-9);
  ExpectClose(SixDToMatrix(MatrixToSixD(r)), r, 1e-12);
  const at::Tensor q = MatrixToQuaternion(r);
  ExpectClose(AxisAngleToQuaternion(QuaternionToAxisAngle(q)), q, 1e-9);
  // Near-identity and near-180-degree rotations are the hard cases.
  const at::Tensor special = torch::tensor({{1e-9, 0.0, 0.0}, {0.0, 3.14159, 0.0}, {0.0, 0.0, -3.1415}, {2e-5, 1e-5, 0.0}},
                                           torch::kDouble);
  const at::Tensor rs = AxisAngleToMatrix(special);
  ExpectClose(AxisAngleToMatrix(MatrixToAxisAngle(rs)), rs, 1e-6);
  ExpectClose(QuaternionToMatrix(MatrixToQuaternion(rs)), rs, 1e-9);
}

TEST(RotationsTest, FloatInputsStayFloat) {
  const at::Tensor aa = torch::randn({4, 5, 3});
  const at::Tensor r = AxisAngleToMatrix(aa);
  EXPECT_EQ(r.scalar_type(), torch::kFloat);
  EXPECT_EQ(r.sizes(), (std::vector<int64_t>{4, 5, 3, 3}));
  ExpectClose(SixDToMatrix(MatrixToSixD(r)), r, 1e-5);
}

TEST(RotationsTest, SixDGramSchmidtGivesRotation) {
  torch::manual_seed(3);
  const at::Tensor six = torch::randn({50, 6}, torch::kDouble);
  const at::Tensor r = SixDToMatrix(six);
  ExpectClose(torch::matmul(r, r.transpose(-1, -2)), torch::eye(3, torch::kDouble).expand({50, 3, 3}), 1e-12);
  ExpectClose(torch::det(r), torch::ones({50}, torch::kDouble), 1e-12);
  // The first column is the normalized first half.
  ExpectClose(r.select(-1, 0), six.narrow(-1, 0, 3) / six.narrow(-1, 0, 3).norm(2, -1, true), 1e-12);
}

TEST(RotationsTest, SlerpEndpointsAndMidpoint) {
  const at::Tensor q0 = AxisAngleToQuaternion(torch::tensor({0.0, 0.0, 0.0}, torch::kDouble));
  const at::Tensor q1 = AxisAngleToQuaternion(torch::tensor({0.0, 1.2, 0.0}, torch::kDouble));
  ExpectClose(Slerp(q0, q1, torch::tensor(0.0, torch::kDouble)), q0, 1e-12);
  ExpectClose(Slerp(q0, q1, torch::tensor(1.0, torch::kDouble)), q1, 1e-12);
  ExpectClose(QuaternionToAxisAngle(Slerp(q0, q1, torch::tensor(0.25, torch::kDouble))),
              torch::tensor({0.0, 0.3, 0.0}, torch::kDouble), 1e-12);
  // Shorter arc: -q1 is the same rotation and must give the same path.
  ExpectClose(Slerp(q0, -q1, torch::tensor(0.5, torch::kDouble)), Slerp(q0, q1, torch::tensor(0.5, torch::kDouble)),
              1e-12);
  // Nearly identical quaternions take the lerp branch and stay unit.
  const at::Tensor q2 = AxisAngleToQuaternion(torch::tensor({0.0, 1.2 + 1e-7, 0.0}, torch::kDouble));
  const at::Tensor mid = Slerp(q1, q2, torch::tensor(0.5, torch::kDouble));
  EXPECT_NEAR(mid.norm().item<double>(), 1.0, 1e-12);
}

TEST(RotationsTest, EulerOrdersRoundTrip) {
  const at::Tensor angles = torch::tensor({{0.3, -0.7, 1.1}, {-2.0, 0.4, 0.2}}, torch::kDouble);
  for (const char* order : {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}) {
    const at::Tensor r = EulerToMatrix(angles, order);
    ExpectClose(MatrixToEuler(r, order), angles, 1e-9);
  }
  // At gimbal lock (middle angle +-90 degrees) the angles are not unique, but
  // they must give the rotation back (bones along a rig's X axis put BVH
  // channels there exactly).
  const at::Tensor locked =
      torch::tensor({{0.4, M_PI / 2, 0.0}, {-1.2, -M_PI / 2, 0.7}, {M_PI, M_PI / 2, M_PI / 2}}, torch::kDouble);
  for (const char* order : {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}) {
    const at::Tensor r = EulerToMatrix(locked, order);
    ExpectClose(EulerToMatrix(MatrixToEuler(r, order), order), r, 1e-9);
    ExpectClose(EulerToMatrix(MatrixToEuler(r.to(torch::kFloat), order), order), r.to(torch::kFloat), 1e-5);
  }
  // "ZXY" means Rz * Rx * Ry.
  const at::Tensor a = torch::tensor({0.3, -0.7, 1.1}, torch::kDouble);
  const at::Tensor expected = torch::matmul(torch::matmul(AxisRotationMatrix(a[0], 'Z'), AxisRotationMatrix(a[1], 'X')),
                                            AxisRotationMatrix(a[2], 'Y'));
  ExpectClose(EulerToMatrix(a, "ZXY"), expected, 1e-12);
}

TEST(RotationsTest, GradientsMatchFiniteDifferences) {
  torch::manual_seed(11);
  CheckGradient([](const at::Tensor& x) { return AxisAngleToMatrix(x); }, torch::randn({3, 3}));
  // At exactly zero the small-angle branch must give the right derivative.
  CheckGradient([](const at::Tensor& x) { return AxisAngleToMatrix(x); }, torch::zeros({1, 3}));
  CheckGradient([](const at::Tensor& x) { return SixDToMatrix(x); }, torch::randn({2, 6}));
  CheckGradient([](const at::Tensor& x) { return QuaternionToMatrix(x); }, torch::randn({2, 4}));
  CheckGradient([](const at::Tensor& x) { return MatrixToAxisAngle(AxisAngleToMatrix(x)); }, torch::randn({2, 3}),
                1e-5);
  CheckGradient([](const at::Tensor& x) { return QuaternionToAxisAngle(x); }, torch::randn({2, 4}));
  CheckGradient(
      [](const at::Tensor& x) {
        return Slerp(AxisAngleToQuaternion(x[0]), AxisAngleToQuaternion(x[1]), torch::tensor(0.3, torch::kDouble));
      },
      torch::randn({2, 3}), 1e-5);
}

TEST(RotationsTest, BadShapesThrowValueErrors) {
  EXPECT_THROW(AxisAngleToMatrix(torch::zeros({4})), c10::ValueError);
  EXPECT_THROW(SixDToMatrix(torch::zeros({5})), c10::ValueError);
  EXPECT_THROW(EulerToMatrix(torch::zeros({3}), "ZX"), c10::ValueError);
  EXPECT_THROW(MatrixToEuler(torch::eye(3), "ZZY"), c10::ValueError);
}

}  // namespace
}  // namespace motionprior::geometry
