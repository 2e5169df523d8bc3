// The sparse skinning kernel (core/body/lbs_kernel.h) against the dense
// reference LBS and against finite differences.
#include "core/body/lbs_kernel.h"

#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include <tuple>

#include "core/body/body_model.h"
#include "core/body/lbs.h"
#include "core/body/smpl_skeleton.h"
#include "core/geometry/rotations.h"
#include "tests/support/body_fixtures.h"
#include "tests/support/test_support.h"

namespace motionprior::body {
namespace {

using testing::BoxModelOptions;
using testing::MakeBoxBodyModelData;

BodyModel MakeModel(BodyModelData data, const std::string& name) {
  auto model = BodyModel::Create(std::move(data), name);
  EXPECT_TRUE(model.ok()) << model.status();
  return *std::move(model);
}

// A random 24-joint model: vertices with 1 to 8 influences (a few with all
// 24), random shape and pose correctives.
BodyModelData RandomModelData(int64_t num_vertices, bool with_posedirs) {
  at::manual_seed(7);
  BodyModelData d;
  const int64_t j = kSmplNumJoints;
  d.parents = SmplParents();
  d.v_template = at::randn({num_vertices, 3}, at::kDouble);
  d.shapedirs = 0.1 * at::randn({num_vertices, 3, 6}, at::kDouble);
  if (with_posedirs) d.posedirs = 0.01 * at::randn({num_vertices, 3, 9 * (j - 1)}, at::kDouble);
  at::Tensor weights = at::rand({num_vertices, j}, at::kDouble);
  const at::Tensor influences = at::randint(1, 9, {num_vertices, 1}, at::kLong);
  const at::Tensor rank = weights.argsort(1, false).argsort(1, false);  // 0 = smallest weight
  at::Tensor keep = rank >= (j - influences);
  keep.narrow(0, 0, 3).fill_(true);  // dense rows
  weights = weights * keep.to(at::kDouble);
  d.weights = weights / weights.sum(1, true);
  d.j_regressor = at::softmax(at::randn({j, num_vertices}, at::kDouble), 1);
  d.faces = at::randint(num_vertices, {num_vertices, 3}, at::kLong);
  return d;
}

struct PoseBatch {
  at::Tensor betas, rotations, translation;
};

PoseBatch RandomPose(const BodyModel& model, int64_t batch, int64_t frames, at::ScalarType dtype,
                     bool requires_grad) {
  at::manual_seed(11);
  PoseBatch p;
  p.betas = at::randn({batch, model.num_betas()}, at::kDouble).to(dtype);
  p.rotations = geometry::AxisAngleToMatrix(0.5 * at::randn({batch, frames, model.num_joints(), 3}, at::kDouble))
                    .to(dtype);
  p.translation = at::randn({batch, frames, 3}, at::kDouble).to(dtype);
  for (at::Tensor* t : {&p.betas, &p.rotations, &p.translation}) t->requires_grad_(requires_grad);
  return p;
}

double MaxAbsDiff(const at::Tensor& a, const at::Tensor& b) {
  return (a.to(at::kDouble) - b.to(at::kDouble)).abs().max().item<double>();
}

double Tolerance(at::ScalarType dtype) { return dtype == at::kFloat ? 1e-5 : 1e-10; }

// Runs the test body with 2 and 3 threads so frame ranges split mid-sequence.
class ThreadsGuard {
 public:
  explicit ThreadsGuard(int n) : saved_(at::get_num_threads()) { at::set_num_threads(n); }
  ~ThreadsGuard() { at::set_num_threads(saved_); }

 private:
  int saved_;
};

// Forces the kernel's baseline (non-AVX2) code for its lifetime.
class BaselineGuard {
 public:
  explicit BaselineGuard(bool baseline) { ForceBaselineSkinningKernel(baseline); }
  ~BaselineGuard() { ForceBaselineSkinningKernel(false); }
};

using ModelCase = std::tuple<std::string, at::ScalarType, bool /*posedirs*/>;

class LbsKernelModelTest : public ::testing::TestWithParam<ModelCase> {
 protected:
  BodyModel Model() const {
    const auto& [kind, dtype, posedirs] = GetParam();
    if (kind == "box") return MakeModel(MakeBoxBodyModelData({.num_betas = 4, .with_posedirs = posedirs}), "box");
    return MakeModel(RandomModelData(300, posedirs), "random");
  }
  at::ScalarType DType() const { return std::get<1>(GetParam()); }
  void ExpectGradientsEqualTheReference() const;
};

TEST_P(LbsKernelModelTest, VerticesEqualTheReference) {
  const BodyModel model = Model();
  for (const auto& [threads, baseline] : {std::pair{1, false}, std::pair{2, false}, std::pair{3, true}}) {
    ThreadsGuard guard(threads);
    BaselineGuard isa(baseline);
    const PoseBatch p = RandomPose(model, 3, 5, DType(), false);
    const PosedBody fast = model.Forward(p.betas, p.rotations, p.translation);
    const PosedBody reference =
        model.Forward(p.betas, p.rotations, p.translation, {.reference_skinning = true});
    ASSERT_EQ(fast.vertices.sizes(), reference.vertices.sizes());
    EXPECT_EQ(fast.vertices.scalar_type(), DType());
    EXPECT_LT(MaxAbsDiff(fast.vertices, reference.vertices), Tolerance(DType())) << threads << " threads, " << SkinningKernelIsa();
    EXPECT_TRUE(at::equal(fast.joints, reference.joints));
  }
}

TEST_P(LbsKernelModelTest, GradientsEqualTheReference) {
  for (bool baseline : {false, true}) {
    SCOPED_TRACE(baseline ? "baseline" : "best instruction set");
    BaselineGuard isa(baseline);
    ExpectGradientsEqualTheReference();
  }
}

void LbsKernelModelTest::ExpectGradientsEqualTheReference() const {
  const BodyModel model = Model();
  ThreadsGuard guard(3);
  // 3 x 5 frames over 3 threads: every task boundary falls inside a sequence.
  const PoseBatch fast_in = RandomPose(model, 3, 5, DType(), true);
  const PoseBatch ref_in = RandomPose(model, 3, 5, DType(), true);
  at::manual_seed(3);
  const at::Tensor weights = at::randn({3, 5, model.num_vertices(), 3}, at::kDouble).to(DType());
  (model.Forward(fast_in.betas, fast_in.rotations, fast_in.translation).vertices * weights).sum().backward();
  (model.Forward(ref_in.betas, ref_in.rotations, ref_in.translation, {.reference_skinning = true}).vertices * weights)
      .sum()
      .backward();
  // Gradients are sums over many vertices: compare relative to their size.
  for (const auto& [fast, ref, name] : {std::tuple{fast_in.betas, ref_in.betas, "betas"},
                                        std::tuple{fast_in.rotations, ref_in.rotations, "rotations"},
                                        std::tuple{fast_in.translation, ref_in.translation, "translation"}}) {
    ASSERT_TRUE(fast.grad().defined()) << name;
    const double scale = std::max(1.0, ref.grad().abs().max().item<double>());
    EXPECT_LT(MaxAbsDiff(fast.grad(), ref.grad()) / scale, 10 * Tolerance(DType())) << name;
  }
}

TEST_P(LbsKernelModelTest, ZeroPoseAndShapeGiveTheTemplate) {
  const BodyModel model = Model();
  const at::ScalarType dtype = DType();
  const at::Tensor betas = at::zeros({2, model.num_betas()}, dtype);
  const at::Tensor rotations = at::eye(3, dtype).expand({2, 4, model.num_joints(), 3, 3});
  const at::Tensor translation = at::zeros({2, 4, 3}, dtype);
  const at::Tensor vertices = model.Forward(betas, rotations, translation).vertices;
  const at::Tensor v_template = model.data().v_template.to(dtype).expand_as(vertices);
  // Weights sum to 1 up to round-off, so a few units in the last place.
  const double eps = dtype == at::kFloat ? 1.2e-7 : 2.3e-16;
  const double scale = model.data().v_template.abs().max().item<double>();
  EXPECT_LE(MaxAbsDiff(vertices, v_template), 4 * eps * scale);
}

INSTANTIATE_TEST_SUITE_P(Models, LbsKernelModelTest,
                         ::testing::Combine(::testing::Values("box", "random"),
                                            ::testing::Values(at::kFloat, at::kDouble), ::testing::Bool()),
                         [](const auto& info) {
                           return std::get<0>(info.param) + (std::get<1>(info.param) == at::kFloat ? "F32" : "F64") +
                                  (std::get<2>(info.param) ? "Posedirs" : "");
                         });

// Central differences of L = sum(c * v) in every input element.
void ExpectGradientsMatchFiniteDifferences(int64_t rest_frames) {
  at::manual_seed(5);
  const int64_t b = 2, t = 3, v = 7, j = 4;
  at::Tensor dense = at::rand({v, j}, at::kDouble) * (at::rand({v, j}, at::kDouble) > 0.4).to(at::kDouble);
  dense.select(1, 0).add_(0.1);  // every vertex has an influence
  dense = dense / dense.sum(1, true);
  const SparseSkinningWeights weights = SparseSkinningWeights::FromDense(dense);
  at::Tensor rest = at::randn({b, rest_frames, v, 3}, at::kDouble).requires_grad_(true);
  at::Tensor transforms = at::randn({b, t, j, 3, 4}, at::kDouble).requires_grad_(true);
  at::Tensor translation = at::randn({b, t, 3}, at::kDouble).requires_grad_(true);
  const at::Tensor c = at::randn({b, t, v, 3}, at::kDouble);
  auto loss = [&]() { return (SkinVertices(rest, transforms, translation, weights) * c).sum().item<double>(); };
  (SkinVertices(rest, transforms, translation, weights) * c).sum().backward();
  const double h = 1e-6;
  for (at::Tensor* x : {&rest, &transforms, &translation}) {
    const at::Tensor grad = x->grad().clone();
    at::NoGradGuard no_grad;
    at::Tensor flat = x->view({-1});
    const at::Tensor grad_flat = grad.view({-1});
    for (int64_t i = 0; i < flat.numel(); ++i) {
      const double saved = flat[i].item<double>();
      flat[i] = saved + h;
      const double up = loss();
      flat[i] = saved - h;
      const double down = loss();
      flat[i] = saved;
      EXPECT_NEAR(grad_flat[i].item<double>(), (up - down) / (2 * h), 1e-6) << "element " << i;
    }
  }
}

TEST(LbsKernelTest, GradientsMatchFiniteDifferencesWithSharedRest) { ExpectGradientsMatchFiniteDifferences(1); }

TEST(LbsKernelTest, GradientsMatchFiniteDifferencesWithPerFrameRest) { ExpectGradientsMatchFiniteDifferences(3); }

TEST(LbsKernelTest, OnlyRequestedGradientsAreComputed) {
  const BodyModel model = MakeModel(MakeBoxBodyModelData(), "box");
  PoseBatch p = RandomPose(model, 2, 3, at::kFloat, false);
  p.rotations.requires_grad_(true);
  model.Forward(p.betas, p.rotations, p.translation).vertices.sum().backward();
  EXPECT_TRUE(p.rotations.grad().defined());
  EXPECT_FALSE(p.betas.grad().defined());
  EXPECT_FALSE(p.translation.grad().defined());
}

TEST(LbsKernelTest, SparseWeightsKeepExactlyTheNonzeros) {
  const at::Tensor dense = at::tensor({0.0, 0.25, 0.75, 1.0, 0.0, 0.0, 0.2, 0.3, 0.5}, at::kDouble).view({3, 3});
  const SparseSkinningWeights w = SparseSkinningWeights::FromDense(dense);
  EXPECT_EQ(w.num_vertices(), 3);
  EXPECT_EQ(w.num_joints, 3);
  EXPECT_EQ(w.max_influences(), 3);
  EXPECT_TRUE(at::equal(w.offsets, at::tensor({0, 2, 3, 6}, at::kInt)));
  EXPECT_TRUE(at::equal(w.joints, at::tensor({1, 2, 0, 0, 1, 2}, at::kInt)));
  EXPECT_TRUE(at::equal(w.weights, at::tensor({0.25, 0.75, 1.0, 0.2, 0.3, 0.5}, at::kDouble)));
}

TEST(LbsKernelTest, MismatchedInputsThrow) {
  const SparseSkinningWeights w = SparseSkinningWeights::FromDense(at::eye(4, at::kFloat));
  const at::Tensor rest = at::zeros({1, 1, 4, 3});
  const at::Tensor transforms = at::zeros({1, 2, 4, 3, 4});
  const at::Tensor translation = at::zeros({1, 2, 3});
  EXPECT_NO_THROW(SkinVertices(rest, transforms, translation, w));
  EXPECT_THROW(SkinVertices(at::zeros({1, 1, 5, 3}), transforms, translation, w), c10::Error);
  EXPECT_THROW(SkinVertices(rest, at::zeros({1, 2, 3, 3, 4}), translation, w), c10::Error);
  EXPECT_THROW(SkinVertices(rest, transforms, at::zeros({1, 3, 3}), w), c10::Error);
  EXPECT_THROW(SkinVertices(rest.to(at::kDouble), transforms, translation, w), c10::Error);
  EXPECT_THROW(SkinVertices(at::zeros({1, 2, 4, 3}).narrow(1, 0, 1).expand({1, 3, 4, 3}), at::zeros({1, 2, 4, 3, 4}),
                            translation, w),
               c10::Error);
}

}  // namespace
}  // namespace motionprior::body
