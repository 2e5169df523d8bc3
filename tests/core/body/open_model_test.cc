// Checks of the committed open body model (models/open_body.npz), which must
// load without ../shared, and of its build from the MakeHuman data (skipped
// without ../shared): the checks issue 3 lists.
#include <ATen/ATen.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <string>

#include "core/body/body_model.h"
#include "core/body/makehuman/open_body_builder.h"
#include "core/body/makehuman/pose_check.h"
#include "core/body/smpl_skeleton.h"
#include "core/io/npz.h"
#include "tests/support/test_support.h"

namespace motionprior::body {
namespace {

const std::string kModelPath = std::string(MOTIONPRIOR_SOURCE_DIR) + "/models/open_body.npz";

class OpenModelTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    absl::StatusOr<BodyModel> loaded = BodyModel::Load(kModelPath);
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    model_ = new BodyModel(*std::move(loaded));
  }
  static void TearDownTestSuite() { delete model_; }

  // Rest vertices [V, 3] and joints [24, 3] for betas (first coefficients).
  static std::pair<at::Tensor, at::Tensor> Rest(std::vector<double> betas) {
    betas.resize(model_->num_betas(), 0.0);
    const at::Tensor v = model_->ShapedVertices(at::tensor(betas, at::kDouble).view({1, -1}))[0];
    return {v, model_->RestJoints(v)};
  }
  static double Stature(const at::Tensor& v) {
    const at::Tensor y = v.select(1, 1);
    return (y.max() - y.min()).item<double>();
  }
  static BodyModel* model_;
};
BodyModel* OpenModelTest::model_ = nullptr;

TEST_F(OpenModelTest, HasTheSmplLayout) {
  EXPECT_EQ(model_->num_joints(), kSmplNumJoints);
  EXPECT_EQ(model_->data().parents, SmplParents());
  EXPECT_GE(model_->num_betas(), 10);
  EXPECT_GT(model_->num_vertices(), 5000);
  EXPECT_LE(model_->num_vertices(), 13380);
  // posedirs are zero (the loader may keep them or drop them).
  if (model_->has_posedirs()) {
    EXPECT_EQ(model_->data().posedirs.abs().max().item<double>(), 0.0);
  }
}

TEST_F(OpenModelTest, LeftAndRightJointsMirrorWithinOneMillimetre) {
  for (double b1 : {-2.0, 0.0, 2.0}) {
    for (double b2 : {-2.0, 0.0, 2.0}) {
      const at::Tensor j = Rest({b1, b2, 1.0}).second;
      for (int64_t i = 0; i < kSmplNumJoints; ++i) {
        const int64_t m = SmplMirrorJoints()[i];
        const double dx = j[i][0].item<double>() + j[m][0].item<double>();
        const double dy = j[i][1].item<double>() - j[m][1].item<double>();
        const double dz = j[i][2].item<double>() - j[m][2].item<double>();
        EXPECT_LT(std::sqrt(dx * dx + dy * dy + dz * dz), 1e-3) << SmplJointNames()[i] << " b1=" << b1;
      }
    }
  }
}

TEST_F(OpenModelTest, MeanStatureIsAdultAndBeta1ChangesItMonotonically) {
  const double mean = Stature(Rest({}).first);
  EXPECT_GT(mean, 1.60);
  EXPECT_LT(mean, 1.80);
  double previous = 0.0;
  for (double b = -3.0; b <= 3.0; b += 0.5) {
    const double s = Stature(Rest({b}).first);
    if (b > -3.0) {
      EXPECT_GT(s, previous + 0.01) << "beta_1 = " << b;
    }
    previous = s;
  }
}

TEST_F(OpenModelTest, WeightsSumToOneAndNoVertexIsUnweighted) {
  const at::Tensor w = model_->data().weights;
  EXPECT_LT((w.sum(1) - 1.0).abs().max().item<double>(), 1e-9);
  EXPECT_GT(std::get<0>(w.max(1)).min().item<double>(), 0.0);
  EXPECT_GE(w.min().item<double>(), 0.0);
}

TEST_F(OpenModelTest, UpperArmsAreHorizontalInTheZeroPose) {
  for (double b1 : {-2.0, 0.0, 2.0}) {
    const at::Tensor j = Rest({b1, -1.0, 1.0}).second;
    for (auto [shoulder, elbow] : {std::pair{kLeftShoulder, kLeftElbow}, std::pair{kRightShoulder, kRightElbow}}) {
      const at::Tensor d = j[elbow] - j[shoulder];
      const double horizontal = std::hypot(d[0].item<double>(), d[2].item<double>());
      const double degrees = std::atan2(std::abs(d[1].item<double>()), horizontal) * 180.0 / M_PI;
      EXPECT_LT(degrees, 5.0) << SmplJointNames()[shoulder] << " beta_1 = " << b1;
    }
    // Left arm along +X (the character's left), right arm along -X.
    EXPECT_GT((j[kLeftWrist][0] - j[kLeftShoulder][0]).item<double>(), 0.3);
    EXPECT_LT((j[kRightWrist][0] - j[kRightShoulder][0]).item<double>(), -0.3);
  }
}

TEST_F(OpenModelTest, MeshIsClosedAndManifold) {
  const at::Tensor f = model_->data().faces;
  std::map<std::pair<int64_t, int64_t>, int> use;
  std::set<int64_t> used_vertices;
  for (int64_t i = 0; i < f.size(0); ++i) {
    for (int k = 0; k < 3; ++k) {
      const int64_t a = f[i][k].item<int64_t>(), b = f[i][(k + 1) % 3].item<int64_t>();
      ++use[{std::min(a, b), std::max(a, b)}];
      used_vertices.insert(a);
    }
  }
  int64_t boundary = 0, non_manifold = 0;
  for (const auto& [edge, n] : use) boundary += n == 1, non_manifold += n > 2;
  EXPECT_EQ(boundary, 0);
  EXPECT_EQ(non_manifold, 0);
  EXPECT_EQ(static_cast<int64_t>(used_vertices.size()), model_->num_vertices());
  // Euler characteristic 2 (genus 0, like the hm08 body) and outward faces (positive volume).
  EXPECT_EQ(model_->num_vertices() - static_cast<int64_t>(use.size()) + f.size(0), 2);
  const at::Tensor v = model_->data().v_template;
  const at::Tensor a = v.index_select(0, f.select(1, 0)), b = v.index_select(0, f.select(1, 1)),
                   c = v.index_select(0, f.select(1, 2));
  EXPECT_GT((a * at::cross(b, c, 1)).sum().item<double>() / 6.0, 0.03);  // an adult's ~0.06 m^3
}

TEST_F(OpenModelTest, LargePoseFlipsFewTrianglesAwayFromTheJoints) {
  for (double b1 : {-2.0, 0.0, 2.0}) {
    absl::StatusOr<makehuman::FlipReport> report =
        makehuman::CountFlippedTriangles(*model_, {b1}, makehuman::LargeTestPose(), 0.10);
    ASSERT_TRUE(report.ok()) << report.status();
    std::printf("beta_1 = %+.0f: %s\n", b1, report->BriefReport().c_str());
    EXPECT_LT(report->flipped, report->faces / 50);                    // < 2 % in all
    EXPECT_LT(report->flipped_away_from_joints, report->faces / 100);  // < 1 % beyond 10 cm (the crotch fold)
    absl::StatusOr<makehuman::FlipReport> far =
        makehuman::CountFlippedTriangles(*model_, {b1}, makehuman::LargeTestPose(), 0.15);
    ASSERT_TRUE(far.ok()) << far.status();
    std::printf("  within 15 cm: %s\n", far->BriefReport().c_str());
    EXPECT_LE(far->flipped_away_from_joints, 4) << far->BriefReport();
  }
}

TEST(OpenModelBuildTest, RebuildReproducesTheCommittedModel) {
  MP_SKIP_WITHOUT_SHARED_DATA(shared);
  makehuman::OpenBodyOptions options;
  options.body_dir = shared + "/body";
  absl::StatusOr<makehuman::OpenBodyBuild> build = makehuman::BuildOpenBodyModel(options);
  ASSERT_TRUE(build.ok()) << build.status();
  std::printf("%s\n", build->summary.BriefReport().c_str());
  EXPECT_EQ(build->summary.boundary_edges, 0);
  EXPECT_LT(build->summary.regressor.max_error_m, 5e-3);
  EXPECT_LT(std::abs(build->summary.mean_upper_arm_elevation_deg[0]), 5.0);
  absl::StatusOr<BodyModel> committed = BodyModel::Load(kModelPath);
  ASSERT_TRUE(committed.ok()) << committed.status();
  const BodyModelData& a = build->data;
  const BodyModelData& b = committed->data();
  ASSERT_TRUE(a.v_template.sizes().equals(b.v_template.sizes()));
  ASSERT_TRUE(a.shapedirs.sizes().equals(b.shapedirs.sizes()));
  EXPECT_LT((a.v_template - b.v_template).abs().max().item<double>(), 1e-6);
  EXPECT_LT((a.shapedirs - b.shapedirs).abs().max().item<double>(), 1e-6);
  EXPECT_LT((a.j_regressor - b.j_regressor).abs().max().item<double>(), 1e-6);
  EXPECT_LT((a.weights - b.weights).abs().max().item<double>(), 1e-6);
  EXPECT_TRUE(a.faces.equal(b.faces.to(at::kLong)));
}

}  // namespace
}  // namespace motionprior::body
