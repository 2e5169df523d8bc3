// The .glb export read back by a small glTF reader of this test's own: the
// container, the accessors, and the joints and skinned vertices a glTF viewer
// would compute from the file, against the body model's own.
#include "core/motion/gltf_export.h"

#include <gtest/gtest.h>

#include <cstring>
#include <nlohmann/json.hpp>

#include "core/geometry/rotations.h"
#include "tests/core/motion/motion_test_util.h"
#include "tests/support/test_support.h"

namespace motionprior::motion {
namespace {

struct Glb {
  nlohmann::json gltf;
  std::string bin;
};

Glb ParseGlb(const std::string& bytes) {
  Glb glb;
  auto word = [&](size_t offset) {
    uint32_t v = 0;
    std::memcpy(&v, bytes.data() + offset, 4);
    return v;
  };
  EXPECT_GE(bytes.size(), 28u);
  EXPECT_EQ(word(0), 0x46546C67u) << "magic 'glTF'";
  EXPECT_EQ(word(4), 2u) << "version";
  EXPECT_EQ(word(8), bytes.size()) << "total length";
  const uint32_t json_length = word(12);
  EXPECT_EQ(word(16), 0x4E4F534Au) << "JSON chunk";
  EXPECT_EQ(json_length % 4, 0u);
  glb.gltf = nlohmann::json::parse(bytes.substr(20, json_length));
  const size_t bin_at = 20 + json_length;
  EXPECT_EQ(word(bin_at + 4), 0x004E4942u) << "BIN chunk";
  glb.bin = bytes.substr(bin_at + 8, word(bin_at));
  EXPECT_EQ(glb.bin.size(), glb.gltf["buffers"][0]["byteLength"].get<size_t>());
  return glb;
}

// An accessor's floats (or integers, widened), [count, width].
at::Tensor Read(const Glb& glb, int index) {
  const auto& accessor = glb.gltf["accessors"][index];
  const auto& view = glb.gltf["bufferViews"][accessor["bufferView"].get<int>()];
  const int64_t count = accessor["count"].get<int64_t>();
  const std::string type = accessor["type"];
  const int64_t width = type == "SCALAR" ? 1 : type == "VEC3" ? 3 : type == "VEC4" ? 4 : 16;
  const char* data = glb.bin.data() + view["byteOffset"].get<size_t>();
  const int component = accessor["componentType"];
  if (component == 5126) return at::from_blob(const_cast<char*>(data), {count, width}, at::kFloat).clone();
  if (component == 5123) return at::from_blob(const_cast<char*>(data), {count, width}, at::kShort).to(at::kLong);
  return at::from_blob(const_cast<char*>(data), {count, width}, at::kInt).to(at::kLong);
}

TEST(GltfExportTest, AViewerComputesTheModelsJointsAndSkinFromTheFile) {
  const body::BodyModel model = BoxModel();
  BodyMotion motion = RandomMotion(9, 30.0, 4, 41, 0.8);
  motion.timestamps = motion.timestamps + 2.0f;  // the file starts at 0 all the same
  motion.name = "walk";
  auto bytes = BodyMotionToGlb(motion, model);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  const Glb glb = ParseGlb(*bytes);
  ASSERT_EQ(glb.gltf["asset"]["version"], "2.0");
  const auto& nodes = glb.gltf["nodes"];
  ASSERT_EQ(nodes.size(), 25u);
  EXPECT_EQ(nodes[0]["name"], "pelvis");
  EXPECT_EQ(nodes[24]["skin"], 0);
  const auto& primitive = glb.gltf["meshes"][0]["primitives"][0];
  const at::Tensor vertices = Read(glb, primitive["attributes"]["POSITION"]);
  const at::Tensor joint_ids = Read(glb, primitive["attributes"]["JOINTS_0"]);
  const at::Tensor weights = Read(glb, primitive["attributes"]["WEIGHTS_0"]);
  ASSERT_EQ(vertices.size(0), model.num_vertices());
  EXPECT_LT((weights.sum(1) - 1).abs().max().item<double>(), 1e-6);
  EXPECT_EQ(Read(glb, primitive["indices"]).numel(), model.data().faces.numel());

  // The animation as a viewer samples it at the key times.
  const auto& animation = glb.gltf["animations"][0];
  EXPECT_EQ(animation["name"], "walk");
  ASSERT_EQ(animation["channels"].size(), 25u);
  const at::Tensor times = Read(glb, animation["samplers"][0]["input"]);
  EXPECT_NEAR(times[0].item<double>(), 0.0, 1e-7);
  EXPECT_NEAR(times[-1].item<double>(), motion.duration(), 1e-5);
  std::vector<at::Tensor> rotations(24);  // [T, 3, 3] per joint
  at::Tensor root;                        // [T, 3]
  for (const auto& channel : animation["channels"]) {
    const at::Tensor values = Read(glb, animation["samplers"][channel["sampler"].get<int>()]["output"]);
    const int node = channel["target"]["node"];
    if (channel["target"]["path"] == "rotation") {
      // glTF (x, y, z, w) -> (w, x, y, z).
      rotations[node] = geometry::QuaternionToMatrix(at::cat({values.narrow(1, 3, 1), values.narrow(1, 0, 3)}, 1));
    } else {
      root = values;
    }
  }
  ASSERT_TRUE(root.defined());
  // Forward kinematics over the node tree, and linear blend skinning with
  // the inverse bind matrices: what the viewer draws.
  const int64_t frames = motion.num_frames();
  std::vector<at::Tensor> world(24), position(24);
  auto parent_of = [&](int64_t j) -> int64_t {
    for (int64_t p = 0; p < 24; ++p) {
      for (const auto& c : nodes[p].value("children", nlohmann::json::array())) {
        if (c.get<int64_t>() == j) return p;
      }
    }
    return -1;
  };
  for (int64_t j = 0; j < 24; ++j) {
    const int64_t p = parent_of(j);
    const std::vector<float> t = nodes[j]["translation"].get<std::vector<float>>();
    const at::Tensor offset = at::tensor(t).reshape({1, 3, 1});
    if (p < 0) {
      world[j] = rotations[j];
      position[j] = root;
    } else {
      world[j] = at::matmul(world[p], rotations[j]);
      position[j] = position[p] + at::matmul(world[p], offset.expand({frames, 3, 1})).squeeze(-1);
    }
  }
  auto posed = model.Pose(motion.betas.unsqueeze(0), ModelledToSmplRotations(motion.rotations).unsqueeze(0),
                          motion.translation.unsqueeze(0));
  ASSERT_TRUE(posed.ok()) << posed.status();
  const at::Tensor joints = at::stack(position, 1);  // [T, 24, 3]
  EXPECT_LT((joints - posed->joints[0]).abs().max().item<double>(), 1e-4);

  const at::Tensor bind = Read(glb, glb.gltf["skins"][0]["inverseBindMatrices"]).reshape({24, 4, 4}).transpose(1, 2);
  at::Tensor skinned = at::zeros({frames, vertices.size(0), 3});
  for (int64_t k = 0; k < 4; ++k) {
    const at::Tensor j = joint_ids.select(1, k);
    // joint matrix = world(j) * inverse_bind(j), applied to the rest vertex.
    const at::Tensor local = (at::matmul(bind.index_select(0, j).narrow(1, 0, 3).narrow(2, 0, 3),
                                         vertices.unsqueeze(-1)).squeeze(-1) +
                              bind.index_select(0, j).narrow(1, 0, 3).select(2, 3));
    const at::Tensor g = at::stack(world, 1).index_select(1, j);  // [T, V, 3, 3]
    const at::Tensor p = joints.index_select(1, j);               // [T, V, 3]
    skinned += weights.select(1, k).reshape({1, -1, 1}) * (at::matmul(g, local.unsqueeze(-1)).squeeze(-1) + p);
  }
  EXPECT_LT((skinned - posed->vertices[0]).abs().max().item<double>(), 1e-4);
}

// A reader that is not ours: Assimp (Debian's assimp-utils, deploy/setup.sh)
// loads the file with its mesh, 24 bones and the animation.
TEST(GltfExportTest, AssimpLoadsTheFile) {
  if (testing::RunShell("command -v assimp > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "assimp (Debian package assimp-utils) is not installed";
  }
  const body::BodyModel model = BoxModel();
  testing::TempDir dir;
  ASSERT_TRUE(WriteBodyMotionGlb(dir.File("motion.glb"), RandomMotion(5, 30.0, 4, 43, 0.5), model).ok());
  std::string out;
  ASSERT_EQ(testing::RunShellLogged("assimp info " + dir.File("motion.glb"), dir.File("assimp.txt"), &out), 0) << out;
  EXPECT_NE(out.find("Meshes:             1"), std::string::npos) << out;
  EXPECT_NE(out.find("Bones:              24"), std::string::npos) << out;
  EXPECT_NE(out.find("Animations:         1"), std::string::npos) << out;
}

TEST(GltfExportTest, BadMotionsAreRefused) {
  const body::BodyModel model = BoxModel();
  BodyMotion motion = RandomMotion(4, 30.0, 4, 42);
  motion.timestamps[2] = motion.timestamps[1];
  const absl::Status status = BodyMotionToGlb(motion, model).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << status;
}

}  // namespace
}  // namespace motionprior::motion
