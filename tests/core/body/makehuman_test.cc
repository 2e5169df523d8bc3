// Tests of the MakeHuman readers and the builder's pieces: synthetic files
// and meshes (always run) and the real ../shared data (skipped without it).
#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <fstream>

#include "core/body/makehuman/formats.h"
#include "core/body/makehuman/joint_regressor.h"
#include "core/body/makehuman/macro_shape.h"
#include "core/body/makehuman/mesh_reduction.h"
#include "core/body/makehuman/shape_pca.h"
#include "core/body/makehuman/source_data.h"
#include "core/body/makehuman/t_pose.h"
#include "tests/support/test_support.h"

namespace motionprior::body::makehuman {
namespace {

void WriteText(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

void WriteGz(const std::string& path, const std::string& text) {
  gzFile f = gzopen(path.c_str(), "wb");
  gzwrite(f, text.data(), static_cast<unsigned>(text.size()));
  gzclose(f);
}

TEST(MakehumanFormatsTest, ReadsObjGroupsAndPolygons) {
  testing::TempDir dir;
  WriteGz(dir.File("m.obj.gz"),
          "# comment\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nvt 0 0\ng body\nf 1/1 2/1 3/1 4/1\n"
          "g joint-a\nf 1/1 2/1 5/1\n");
  absl::StatusOr<ObjMesh> mesh = ReadObj(dir.File("m.obj.gz"));
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  EXPECT_EQ(mesh->vertices.rows(), 5);
  ASSERT_EQ(mesh->faces.size(), 2u);
  EXPECT_EQ(mesh->faces[0], (std::vector<int32_t>{0, 1, 2, 3}));
  EXPECT_EQ(mesh->face_group[1], "joint-a");
  EXPECT_EQ(mesh->group_vertices["joint-a"], (std::vector<int32_t>{0, 1, 4}));
  EXPECT_DOUBLE_EQ(MeanOf(mesh->vertices, mesh->group_vertices["joint-a"]).z(), 1.0 / 3);
}

TEST(MakehumanFormatsTest, ObjErrorsNameTheLine) {
  testing::TempDir dir;
  WriteText(dir.File("bad.obj"), "v 0 0 0\nv 1 0 0\nf 1 2 7\n");
  absl::StatusOr<ObjMesh> mesh = ReadObj(dir.File("bad.obj"));
  ASSERT_FALSE(mesh.ok());
  EXPECT_NE(std::string(mesh.status().message()).find("bad.obj:3"), std::string::npos) << mesh.status();
  EXPECT_EQ(ReadObj(dir.File("missing.obj")).status().code(), absl::StatusCode::kNotFound);
}

TEST(MakehumanFormatsTest, ReadsTargetsAndRejectsBadLines) {
  testing::TempDir dir;
  WriteText(dir.File("t.target"), "# header\n3 0.1 -0.2 0.3\n7 1 2 3\n");
  absl::StatusOr<Target> t = ReadTarget(dir.File("t.target"));
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->vertex, (std::vector<int32_t>{3, 7}));
  EXPECT_DOUBLE_EQ(t->offset(0, 1), -0.2);
  WriteText(dir.File("bad.target"), "3 0.1 -0.2\n");
  EXPECT_FALSE(ReadTarget(dir.File("bad.target")).ok());
}

TEST(MakehumanFormatsTest, MirrorMustBeAnInvolution) {
  testing::TempDir dir;
  WriteText(dir.File("ok.mirror"), "0 1 l\n1 0 r\n2 2 m\n");
  absl::StatusOr<MirrorMap> m = ReadMirror(dir.File("ok.mirror"));
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->mirror, (std::vector<int32_t>{1, 0, 2}));
  EXPECT_EQ(m->side[2], 'm');
  WriteText(dir.File("bad.mirror"), "0 1 l\n1 2 r\n2 2 m\n");
  EXPECT_FALSE(ReadMirror(dir.File("bad.mirror")).ok());
}

TEST(MakehumanFormatsTest, ReadsWeightsAndSkeletons) {
  testing::TempDir dir;
  WriteText(dir.File("w.json"), R"({"weights": {"a": [[0, 0.5], [2, 1.0]], "b": []}})");
  absl::StatusOr<BoneWeights> w = ReadWeights(dir.File("w.json"));
  ASSERT_TRUE(w.ok()) << w.status();
  EXPECT_EQ((*w)["a"].size(), 2u);
  EXPECT_DOUBLE_EQ((*w)["a"][0].second, 0.5);
  WriteText(dir.File("bad.json"), R"({"weights": {"a": [[0]]}})");
  EXPECT_FALSE(ReadWeights(dir.File("bad.json")).ok());
  WriteText(dir.File("s.mhskel"),
            R"({"bones": {"root": {"head": "h", "tail": "t", "parent": null}}, "joints": {"h": [0, 1], "t": [2]}})");
  absl::StatusOr<Skeleton> s = ReadMhskel(dir.File("s.mhskel"));
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->bones["root"].parent, "");
  EXPECT_EQ(s->joints["h"].size(), 2u);
}

TEST(MacroShapeTest, WeightsFollowTheAnchors) {
  MacroParameters p;
  p.gender = 1.0, p.age = 0.75, p.muscle = 0.5, p.weight = 0.25, p.height = 0.5, p.proportions = 1.0;
  p.african = 0, p.asian = 0, p.caucasian = 2;
  absl::StatusOr<std::vector<std::pair<std::string, double>>> w = MacroTargetWeights(p);
  ASSERT_TRUE(w.ok()) << w.status();
  std::map<std::string, double> m(w->begin(), w->end());
  EXPECT_DOUBLE_EQ(m["caucasian-male-young.target.gz"], 0.5);
  EXPECT_DOUBLE_EQ(m["caucasian-male-old.target.gz"], 0.5);
  EXPECT_EQ(m.count("african-male-old.target.gz"), 0u);
  EXPECT_DOUBLE_EQ(m["universal-male-old-averagemuscle-minweight.target.gz"], 0.5 * 0.5);
  EXPECT_DOUBLE_EQ(m["proportions/male-old-averagemuscle-averageweight-idealproportions.target.gz"], 0.5 * 0.5);
  for (const auto& [name, weight] : m) EXPECT_EQ(name.find("height/"), std::string::npos) << name;
  double universal = 0;
  for (const auto& [name, weight] : m) universal += name.rfind("universal-", 0) == 0 ? weight : 0.0;
  EXPECT_NEAR(universal, 1.0, 1e-12);
  p.age = 1.5;
  EXPECT_FALSE(MacroTargetWeights(p).ok());
}

// A UV sphere symmetric under x -> -x, with its mirror map.
struct Sphere {
  Positions v;
  Triangles f;
  std::vector<int32_t> mirror;
};
Sphere MakeSphere(int rings, int segments) {
  Sphere s;
  std::vector<Eigen::Vector3d> pts{{0, 1, 0}};
  for (int r = 1; r < rings; ++r) {
    const double theta = M_PI * r / rings;
    for (int k = 0; k < segments; ++k) {
      const double phi = 2 * M_PI * k / segments;
      pts.push_back({std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi)});
    }
  }
  pts.push_back({0, -1, 0});
  const int n = static_cast<int>(pts.size());
  s.v.resize(n, 3);
  for (int i = 0; i < n; ++i) s.v.row(i) = pts[i];
  auto id = [&](int r, int k) { return 1 + (r - 1) * segments + ((k % segments) + segments) % segments; };
  std::vector<std::array<int32_t, 3>> tris;
  for (int k = 0; k < segments; ++k) {
    tris.push_back({0, id(1, k + 1), id(1, k)});
    tris.push_back({n - 1, id(rings - 1, k), id(rings - 1, k + 1)});
    for (int r = 1; r + 1 < rings; ++r) {
      tris.push_back({id(r, k), id(r, k + 1), id(r + 1, k)});
      tris.push_back({id(r, k + 1), id(r + 1, k + 1), id(r + 1, k)});
    }
  }
  s.f.resize(static_cast<int64_t>(tris.size()), 3);
  for (size_t i = 0; i < tris.size(); ++i) s.f.row(static_cast<int64_t>(i)) << tris[i][0], tris[i][1], tris[i][2];
  s.mirror.resize(n);
  s.mirror[0] = 0, s.mirror[n - 1] = n - 1;
  for (int r = 1; r < rings; ++r) {
    for (int k = 0; k < segments; ++k) s.mirror[id(r, k)] = id(r, segments / 2 - k);  // phi -> pi - phi
  }
  return s;
}

TEST(MeshReductionTest, KeepsASphereClosedSymmetricAndClose) {
  const Sphere s = MakeSphere(24, 32);
  ASSERT_EQ(CountBoundaryEdges(s.f), 0);
  absl::StatusOr<ReducedMesh> r = ReduceMesh(s.v, s.f, s.mirror, 300);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_LE(r->kept.size(), 310u);
  EXPECT_GT(r->kept.size(), 200u);
  EXPECT_EQ(CountBoundaryEdges(r->faces), 0);
  EXPECT_EQ(CountNonManifoldEdges(r->faces), 0);
  for (size_t i = 0; i < r->kept.size(); ++i) {
    const int32_t m = r->mirror[i];
    ASSERT_GE(m, 0);
    EXPECT_EQ(s.mirror[r->kept[i]], r->kept[m]);
  }
  Positions reduced(static_cast<int64_t>(r->kept.size()), 3);
  for (size_t i = 0; i < r->kept.size(); ++i) reduced.row(static_cast<int64_t>(i)) = s.v.row(r->kept[i]);
  const SurfaceDistance d = MeshSurfaceDistance(s.v, s.f, reduced, r->faces, 5000, 1);
  EXPECT_LT(d.chamfer, 0.02);
  EXPECT_LT(d.max, 0.1);
  // A bad mirror map is refused.
  std::vector<int32_t> bad = s.mirror;
  bad[1] = 2;
  EXPECT_FALSE(ReduceMesh(s.v, s.f, bad, 300).ok());
}

TEST(ShapePcaTest, RecoversPlantedDirectionsInStdUnits) {
  // Samples x = 3 * a * e0 + 1 * b * e1 with a, b = +-1 balanced: std 3 and 1.
  RowMatrix x(8, 4);
  for (int i = 0; i < 8; ++i) {
    const double a = (i & 1) ? 1 : -1, b = (i & 2) ? 1 : -1;
    x.row(i) << 10 + 3 * a, 5 + b, 0, 2;
  }
  absl::StatusOr<ShapePca> pca = ComputeShapePca(x, 2);
  ASSERT_TRUE(pca.ok()) << pca.status();
  EXPECT_NEAR(pca->mean[0], 10, 1e-12);
  const double scale = std::sqrt(8.0 / 7.0);  // sample std with N - 1
  EXPECT_NEAR(pca->directions(0, 0), 3 * scale, 1e-9);
  EXPECT_NEAR(pca->directions(1, 1), 1 * scale, 1e-9);
  EXPECT_NEAR(pca->variance[0] / pca->total_variance, 0.9, 1e-9);
  EXPECT_FALSE(ComputeShapePca(x, 8).ok());
}

TEST(TPoseTest, StraightensABentArmOntoTheXAxis) {
  Joints j = Joints::Zero();
  j.row(kLeftShoulder) << 0.2, 1.4, 0;
  j.row(kLeftElbow) << 0.4, 1.2, 0;   // 45 degrees down
  j.row(kLeftWrist) << 0.5, 1.0, 0.2;  // bent forward
  j.row(kLeftHand) << 0.5, 0.95, 0.3;
  const Joints posed = SkinWithWorldRotations(Positions(0, 3), j, Weights(0, kSmplNumJoints), TPoseRotations(j)).joints;
  EXPECT_NEAR(ElevationDegrees(posed, kLeftShoulder, kLeftElbow), 0.0, 1e-9);
  EXPECT_NEAR(posed(kLeftWrist, 1), posed(kLeftShoulder, 1), 1e-9);
  EXPECT_NEAR(posed(kLeftHand, 2), 0.0, 1e-9);
  // Bone lengths survive.
  EXPECT_NEAR((posed.row(kLeftWrist) - posed.row(kLeftElbow)).norm(), (j.row(kLeftWrist) - j.row(kLeftElbow)).norm(),
              1e-12);
}

TEST(MakehumanSourceTest, LoadsTheRealDataOntoTheSmplTree) {
  MP_SKIP_WITHOUT_SHARED_DATA(shared);
  absl::StatusOr<SourceData> s = LoadSourceData(shared + "/body");
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->num_body_vertices, 13380);
  EXPECT_EQ(s->body_faces.rows(), 26756);
  EXPECT_EQ(CountBoundaryEdges(s->body_faces), 0);
  for (int64_t v = 0; v < s->num_body_vertices; ++v) {
    ASSERT_NEAR(s->weights.row(v).sum(), 1.0, 1e-12) << "vertex " << v;
    for (int64_t j = 0; j < kSmplNumJoints; ++j) {
      ASSERT_DOUBLE_EQ(s->weights(v, j), s->weights(s->mirror[v], SmplMirrorJoints()[j])) << v << " " << j;
    }
  }
  // Joint heights above the soles as the data's README states (0.889 m pelvis, 0.447 m knees).
  const Joints j = JointsFromCubes(*s, s->base_vertices * 0.1);
  const double soles = s->base_vertices.topRows(s->num_body_vertices).col(1).minCoeff() * 0.1;
  EXPECT_NEAR(j(kPelvis, 1) - soles, 0.889, 0.005);
  EXPECT_NEAR(j(kLeftKnee, 1) - soles, 0.447, 0.005);
  EXPECT_LT(ElevationDegrees(j, kLeftShoulder, kLeftElbow), -40.0);  // the A-pose
}

}  // namespace
}  // namespace motionprior::body::makehuman
