#include "core/body/body_model.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>

#include "core/body/mesh_io.h"
#include "core/body/smpl_skeleton.h"
#include "core/geometry/rotations.h"
#include "core/io/npy_tensor.h"
#include "core/io/npz.h"
#include "tests/support/body_fixtures.h"
#include "tests/support/test_support.h"

namespace motionprior::body {
namespace {

using testing::BoxFirstVertex;
using testing::BoxModelOptions;
using testing::MakeBoxBodyModelData;

BodyModel BoxModel(const BoxModelOptions& options = {}) {
  auto model = BodyModel::Create(MakeBoxBodyModelData(options), "box");
  EXPECT_TRUE(model.ok()) << model.status();
  return *std::move(model);
}

at::Tensor RestRotations(int64_t b, int64_t t, int64_t j, torch::Dtype dtype = torch::kDouble) {
  return torch::eye(3, dtype).expand({b, t, j, 3, 3}).clone();
}

// The arrays of a model as an SMPL .npz would store them.
std::map<std::string, io::NpyArray> ModelArrays(const BodyModelData& d) {
  std::map<std::string, io::NpyArray> arrays;
  arrays["v_template"] = io::TensorToNpy(d.v_template);
  arrays["shapedirs"] = io::TensorToNpy(d.shapedirs);
  arrays["J_regressor"] = io::TensorToNpy(d.j_regressor);
  arrays["weights"] = io::TensorToNpy(d.weights);
  arrays["f"] = io::TensorToNpy(d.faces.to(torch::kInt));
  std::vector<uint32_t> kintree;
  for (int64_t p : d.parents) kintree.push_back(p < 0 ? 4294967295u : static_cast<uint32_t>(p));
  for (size_t i = 0; i < d.parents.size(); ++i) kintree.push_back(static_cast<uint32_t>(i));
  arrays["kintree_table"] = io::NpyArray::FromUInt32({2, static_cast<int64_t>(d.parents.size())}, kintree.data());
  return arrays;
}

TEST(BodyModelTest, SaveLoadRoundTripKeepsEveryArray) {
  testing::TempDir dir;
  const BodyModel model = BoxModel({.num_betas = 4, .with_posedirs = true});
  ASSERT_TRUE(model.Save(dir.File("box.npz")).ok());
  auto loaded = BodyModel::Load(dir.File("box.npz"));
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->fingerprint(), model.fingerprint());
  EXPECT_TRUE(torch::equal(loaded->data().v_template, model.data().v_template));
  EXPECT_TRUE(torch::equal(loaded->data().posedirs, model.data().posedirs));
  EXPECT_EQ(loaded->data().parents, SmplParents());
  EXPECT_EQ(loaded->num_betas(), 4);
  EXPECT_EQ(loaded->num_body_joints(), 24);
}

TEST(BodyModelTest, LoadsFloat32UInt32AndNoPosedirs) {
  testing::TempDir dir;
  const BodyModelData data = MakeBoxBodyModelData();
  auto arrays = ModelArrays(data);
  arrays["v_template"] = io::TensorToNpy(data.v_template.to(torch::kFloat));
  arrays["shapedirs"] = io::TensorToNpy(data.shapedirs.to(torch::kFloat));
  ASSERT_TRUE(io::WriteNpz(dir.File("f32.npz"), arrays).ok());
  auto model = BodyModel::Load(dir.File("f32.npz"));
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_FALSE(model->has_posedirs());
  EXPECT_LT((model->data().v_template - data.v_template).abs().max().item<double>(), 1e-6);
}

TEST(BodyModelTest, ZeroPoseAndBetasGiveTemplateExactly) {
  const BodyModel model = BoxModel({.with_posedirs = true, .blend_weights = false});
  const auto posed = model.Pose(torch::zeros({2, 4}, torch::kDouble), RestRotations(2, 3, 24),
                                torch::zeros({2, 3, 3}, torch::kDouble));
  ASSERT_TRUE(posed.ok()) << posed.status();
  EXPECT_EQ(posed->vertices.sizes(), (std::vector<int64_t>{2, 3, model.num_vertices(), 3}));
  EXPECT_TRUE(torch::equal(posed->vertices[1][2], model.data().v_template));
  // Joints are J_regressor . v.
  EXPECT_LT((posed->joints[0][0] - torch::matmul(model.data().j_regressor, model.data().v_template)).abs().max()
                .item<double>(),
            1e-12);
  // With blended weights (rows summing to 1 in floating point) and the
  // shared-rest-pose path, to machine precision.
  const BodyModel blended = BoxModel({.blend_weights = true});
  const auto rest = blended.Pose(torch::zeros({1, 4}, torch::kDouble), RestRotations(1, 2, 24),
                                 torch::zeros({1, 2, 3}, torch::kDouble));
  ASSERT_TRUE(rest.ok());
  EXPECT_LT((rest->vertices[0][1] - blended.data().v_template).abs().max().item<double>(), 1e-15);
}

TEST(BodyModelTest, JointsFollowTheRegressorForAnyShape) {
  const BodyModel model = BoxModel();
  const at::Tensor betas = torch::tensor({{0.5, -1.0, 2.0, 0.3}}, torch::kDouble);
  const at::Tensor v = model.ShapedVertices(betas);
  const auto posed = model.Pose(betas, RestRotations(1, 1, 24), torch::zeros({1, 1, 3}, torch::kDouble));
  ASSERT_TRUE(posed.ok());
  EXPECT_LT((posed->joints[0][0] - torch::matmul(model.data().j_regressor, v[0])).abs().max().item<double>(), 1e-12);
  EXPECT_LT((posed->vertices[0][0] - v[0]).abs().max().item<double>(), 1e-12);
}

TEST(BodyModelTest, RotatingOneJointMovesOnlyItsSubtree) {
  const BodyModel model = BoxModel({.blend_weights = false});
  at::Tensor rotations = RestRotations(1, 1, 24);
  rotations[0][0][kLeftElbow] = geometry::AxisAngleToMatrix(torch::tensor({0.0, 0.0, 1.0}, torch::kDouble));
  const auto posed = model.Pose(torch::zeros({1, 0}, torch::kDouble), rotations, torch::zeros({1, 1, 3}, torch::kDouble));
  ASSERT_TRUE(posed.ok());
  const at::Tensor moved = (posed->vertices[0][0] - model.data().v_template).norm(2, -1) > 1e-9;
  // Left elbow's subtree: elbow, wrist, hand. Their boxes move; no other does.
  for (int64_t j = 0; j < 24; ++j) {
    const bool in_subtree = j == kLeftElbow || j == kLeftWrist || j == kLeftHand;
    for (int c = 0; c < 8; ++c) {
      EXPECT_EQ(moved[BoxFirstVertex(j) + c].item<bool>(), in_subtree) << "joint " << j << " corner " << c;
    }
  }
  // The wrist box orbits the elbow by 1 rad about Z: its distance to the elbow is kept.
  const at::Tensor elbow = model.data().j_regressor[kLeftElbow].matmul(model.data().v_template);
  const at::Tensor before = (model.data().v_template[BoxFirstVertex(kLeftWrist)] - elbow).norm();
  const at::Tensor after = (posed->vertices[0][0][BoxFirstVertex(kLeftWrist)] - elbow).norm();
  EXPECT_NEAR(before.item<double>(), after.item<double>(), 1e-12);
  EXPECT_TRUE(moved[BoxFirstVertex(kLeftWrist)].item<bool>());
}

TEST(BodyModelTest, TranslationShiftsEverything) {
  const BodyModel model = BoxModel();
  const at::Tensor gamma = torch::tensor({0.1, -0.2, 0.3}, torch::kDouble).view({1, 1, 3});
  const auto posed = model.Pose(torch::zeros({1, 4}, torch::kDouble), RestRotations(1, 1, 24), gamma);
  ASSERT_TRUE(posed.ok());
  EXPECT_LT((posed->vertices[0][0] - model.data().v_template - gamma[0]).abs().max().item<double>(), 1e-12);
}

TEST(BodyModelTest, PosedirsPathMatchesSharedRestPathWithoutCorrectives) {
  // With posedirs present but the pose at rest the correctives vanish: both
  // skinning paths must agree for a real pose when posedirs are all zero.
  BodyModelData data = MakeBoxBodyModelData();
  data.posedirs = torch::zeros({data.v_template.size(0), 3, 9 * 23}, torch::kDouble);
  auto with = BodyModel::Create(data, "with");
  ASSERT_TRUE(with.ok());
  const BodyModel without = BoxModel();
  torch::manual_seed(5);
  const at::Tensor rotations = geometry::AxisAngleToMatrix(torch::randn({2, 3, 24, 3}, torch::kDouble) * 0.5);
  const at::Tensor betas = torch::randn({2, 4}, torch::kDouble);
  const at::Tensor gamma = torch::randn({2, 3, 3}, torch::kDouble);
  const auto a = with->Forward(betas, rotations, gamma);
  const auto b = without.Forward(betas, rotations, gamma);
  EXPECT_LT((a.vertices - b.vertices).abs().max().item<double>(), 1e-12);
  // Non-zero correctives move the vertices of rotated boxes.
  const BodyModel corrected = BoxModel({.with_posedirs = true});
  const auto c = corrected.Forward(betas, rotations, gamma);
  EXPECT_GT((c.vertices - b.vertices).abs().max().item<double>(), 1e-4);
}

TEST(BodyModelTest, FloatAndDoubleAgree) {
  const BodyModel model = BoxModel();
  torch::manual_seed(1);
  const at::Tensor rotations = geometry::AxisAngleToMatrix(torch::randn({1, 4, 24, 3}, torch::kDouble));
  const at::Tensor betas = torch::randn({1, 4}, torch::kDouble);
  const at::Tensor gamma = torch::randn({1, 4, 3}, torch::kDouble);
  const auto d = model.Forward(betas, rotations, gamma);
  const auto f = model.Forward(betas.to(torch::kFloat), rotations.to(torch::kFloat), gamma.to(torch::kFloat));
  EXPECT_EQ(f.vertices.scalar_type(), torch::kFloat);
  EXPECT_LT((f.vertices.to(torch::kDouble) - d.vertices).abs().max().item<double>(), 1e-5);
}

// Finite differences of a random projection of the vertices, against autograd.
TEST(BodyModelTest, GradientsMatchFiniteDifferences) {
  const BodyModel model = BoxModel({.with_posedirs = true});
  torch::manual_seed(2);
  const at::Tensor axis_angle = (torch::randn({1, 2, 24, 3}, torch::kDouble) * 0.4).requires_grad_(true);
  const at::Tensor betas = torch::randn({1, 4}, torch::kDouble).requires_grad_(true);
  const at::Tensor gamma = torch::randn({1, 2, 3}, torch::kDouble).requires_grad_(true);
  const at::Tensor weights = torch::randn({1, 2, model.num_vertices(), 3}, torch::kDouble);
  auto loss = [&](const at::Tensor& aa, const at::Tensor& b, const at::Tensor& g) {
    return (model.Forward(b, geometry::AxisAngleToMatrix(aa), g).vertices * weights).sum();
  };
  const auto grads = torch::autograd::grad({loss(axis_angle, betas, gamma)}, {axis_angle, betas, gamma});
  const double h = 1e-6;
  auto check = [&](const at::Tensor& x, const at::Tensor& grad, int which, std::vector<int64_t> probes) {
    for (int64_t i : probes) {
      at::Tensor plus = x.detach().clone(), minus = x.detach().clone();
      plus.view(-1)[i] += h;
      minus.view(-1)[i] -= h;
      auto eval = [&](const at::Tensor& v) {
        return loss(which == 0 ? v : axis_angle.detach(), which == 1 ? v : betas.detach(),
                    which == 2 ? v : gamma.detach())
            .item<double>();
      };
      const double fd = (eval(plus) - eval(minus)) / (2 * h);
      EXPECT_NEAR(grad.view(-1)[i].item<double>(), fd, 1e-5 * std::max(1.0, std::abs(fd))) << which << ":" << i;
    }
  };
  check(axis_angle, grads[0], 0, {0, 1, 2, 5, 13, 40, 61, 100, 143});
  check(betas, grads[1], 1, {0, 1, 2, 3});
  check(gamma, grads[2], 2, {0, 1, 2, 3, 4, 5});
}

// SMPL-H layout: 52 joints (22 body + 30 hand); poses of the 22 body joints
// alone are accepted and the hands stay at rest.
TEST(BodyModelTest, AcceptsSmplHAndExposesBodyJoints) {
  const BodyModelData box = MakeBoxBodyModelData();
  BodyModelData data = box;
  const int64_t extra = kSmplHNumJoints - kSmplNumJoints;
  // Hand joints hang off the wrists; they get no vertices.
  for (int64_t i = 0; i < extra; ++i) data.parents.push_back(i < extra / 2 ? kLeftWrist : kRightWrist);
  data.weights = torch::cat({box.weights, torch::zeros({box.weights.size(0), extra}, torch::kDouble)}, 1);
  data.j_regressor = torch::cat({box.j_regressor, box.j_regressor.narrow(0, kLeftWrist, 1).repeat({extra, 1})}, 0);
  auto model = BodyModel::Create(data, "smplh_box");
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->num_joints(), 52);
  EXPECT_EQ(model->num_body_joints(), 22);
  const auto posed = model->Pose(torch::zeros({1, 4}, torch::kDouble), RestRotations(1, 2, 22),
                                 torch::zeros({1, 2, 3}, torch::kDouble));
  ASSERT_TRUE(posed.ok()) << posed.status();
  EXPECT_EQ(posed->joints.size(2), 52);
  EXPECT_LT((posed->vertices[0][1] - box.v_template).abs().max().item<double>(), 1e-12);
  EXPECT_FALSE(model->Pose(torch::zeros({1, 4}, torch::kDouble), RestRotations(1, 2, 23),
                           torch::zeros({1, 2, 3}, torch::kDouble))
                   .ok());
}

TEST(BodyModelTest, BadFilesGiveErrorsNamingFileAndKey) {
  testing::TempDir dir;
  const BodyModelData data = MakeBoxBodyModelData();
  auto expect_error = [&](const std::map<std::string, io::NpyArray>& arrays, const std::string& key,
                          const std::string& phrase) {
    const std::string path = dir.File("bad_" + key + ".npz");
    ASSERT_TRUE(io::WriteNpz(path, arrays).ok());
    auto model = BodyModel::Load(path);
    ASSERT_FALSE(model.ok()) << key;
    const std::string message(model.status().message());
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(key), std::string::npos) << message;
    EXPECT_NE(message.find(phrase), std::string::npos) << message;
  };
  auto arrays = ModelArrays(data);
  arrays.erase("weights");
  expect_error(arrays, "weights", "missing key");

  arrays = ModelArrays(data);
  arrays["shapedirs"] = io::TensorToNpy(torch::zeros({5, 3, 2}, torch::kDouble));
  expect_error(arrays, "shapedirs", "expected shape");

  arrays = ModelArrays(data);
  at::Tensor v = data.v_template.clone();
  v[3][1] = std::nan("");
  arrays["v_template"] = io::TensorToNpy(v);
  expect_error(arrays, "v_template", "NaN");

  arrays = ModelArrays(data);
  arrays["J_regressor"] = io::NpyArray::FromString("not numbers");
  expect_error(arrays, "J_regressor", "expected float32 or float64");

  arrays = ModelArrays(data);
  arrays["weights"] = io::TensorToNpy(data.weights * 2.0);
  expect_error(arrays, "weights", "sum to");

  arrays = ModelArrays(data);
  arrays["f"] = io::TensorToNpy(data.faces.to(torch::kInt) + 1000);
  expect_error(arrays, "f", "face vertex indices");

  // A truncated archive is an error naming the file, not a crash.
  ASSERT_TRUE(io::WriteNpz(dir.File("good.npz"), ModelArrays(data)).ok());
  std::ifstream in(dir.File("good.npz"), std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  std::ofstream(dir.File("cut.npz"), std::ios::binary) << bytes.substr(0, bytes.size() * 2 / 3);
  auto cut = BodyModel::Load(dir.File("cut.npz"));
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.status().message().find("cut.npz"), std::string::npos);
}

TEST(BodyModelTest, PoseRejectsBadArguments) {
  const BodyModel model = BoxModel();
  const at::Tensor betas = torch::zeros({1, 4}, torch::kDouble);
  const at::Tensor gamma = torch::zeros({1, 2, 3}, torch::kDouble);
  EXPECT_FALSE(model.Pose(betas, RestRotations(1, 2, 5), gamma).ok());
  EXPECT_FALSE(model.Pose(torch::zeros({1, 9}, torch::kDouble), RestRotations(1, 2, 24), gamma).ok());
  EXPECT_FALSE(model.Pose(betas, RestRotations(1, 2, 24), torch::zeros({1, 3, 3}, torch::kDouble)).ok());
  at::Tensor nan_rotations = RestRotations(1, 2, 24);
  nan_rotations[0][1][3][0][0] = std::nan("");
  const auto nan = model.Pose(betas, nan_rotations, gamma);
  ASSERT_FALSE(nan.ok());
  EXPECT_NE(nan.status().message().find("local_rotations"), std::string::npos);
}

TEST(MeshIoTest, WritesObjAndPly) {
  testing::TempDir dir;
  const BodyModel model = BoxModel();
  ASSERT_TRUE(WriteMesh(dir.File("m.obj"), model.data().v_template, model.data().faces).ok());
  ASSERT_TRUE(WriteMesh(dir.File("m.ply"), model.data().v_template, model.data().faces).ok());
  EXPECT_FALSE(WriteMesh(dir.File("m.stl"), model.data().v_template, model.data().faces).ok());
  std::ifstream obj(dir.File("m.obj"));
  int v = 0, f = 0;
  for (std::string line; std::getline(obj, line);) {
    v += line.rfind("v ", 0) == 0;
    f += line.rfind("f ", 0) == 0;
  }
  EXPECT_EQ(v, model.num_vertices());
  EXPECT_EQ(f, model.data().faces.size(0));
}

}  // namespace
}  // namespace motionprior::body
