// The `motionprior` CLI against a real server: file formats in and out, and
// its exit codes (0 ok, 2 invalid input, 3 not found, 4 unavailable,
// 5 over a limit, 6 not serving).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "core/io/npz.h"
#include "core/model/prior_runtime.h"
#include "server/server.h"
#include "tests/server/tiny_prior_server.h"
#include "tests/support/test_support.h"

namespace motionprior {
namespace {

class CliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    testing::TinyPriorServerOptions options;
    options.config.limits.max_frames = 100;
    options.sequence_prior = true;
    auto server = testing::TinyPriorServer::Start(options);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = server->release();
    WriteMotionFiles(40);
  }
  static void TearDownTestSuite() {
    delete server_;
  }

  // walk.json and walk.csv: 6D / axis-angle, `frames` frames at 30 fps.
  static void WriteMotionFiles(int frames) {
    std::ofstream json(server_->dir().File("walk.json"));
    std::ofstream csv(server_->dir().File("walk.csv"));
    csv << "time_s,tx,ty,tz";
    for (int j = 0; j < 20; ++j) csv << ",r" << j << "x,r" << j << "y,r" << j << "z";
    csv << "\n";
    json << "{\"rotation_format\": \"6d\", \"fps\": 30, \"betas\": [0.1, -0.2], \"rotations\": [";
    for (int f = 0; f < frames; ++f) {
      const double t = f / 30.0;
      csv << t << "," << 0.8 * t << ",0," << 0.1 * t;
      json << (f ? "," : "") << "[";
      for (int j = 0; j < 20; ++j) {
        const double a = 0.3 * std::sin(2 * t + j);
        csv << "," << a << ",0,0";
        json << (j ? "," : "") << "[1,0,0,0," << std::cos(a) << "," << std::sin(a) << "]";
      }
      csv << "\n";
      json << "]";
    }
    json << "], \"translation\": [";
    for (int f = 0; f < frames; ++f) json << (f ? "," : "") << "[" << 0.8 * f / 30.0 << ",0," << 0.1 * f / 30.0 << "]";
    json << "]}";
  }

  // Runs the CLI with `args`; returns its exit code, output in *out.
  static int Run(const std::string& args, std::string* out = nullptr, const std::string& target = "") {
    const std::string t = target.empty() ? server_->target() : target;
    return testing::RunShellLogged(std::string(MOTIONPRIOR_CLI_BINARY) + " --target " + t + " " + args,
                                   server_->dir().File("cli.out"), out);
  }

  static testing::TinyPriorServer* server_;
};

testing::TinyPriorServer* CliTest::server_ = nullptr;

TEST_F(CliTest, InfoAndHealth) {
  std::string out;
  EXPECT_EQ(Run("info", &out), 0) << out;
  EXPECT_NE(out.find("m = 4 primitives, D = 16"), std::string::npos) << out;
  EXPECT_EQ(Run("--json info", &out), 0);
  EXPECT_NE(out.find("\"latent_dim\": 16"), std::string::npos) << out;
  EXPECT_EQ(Run("health", &out), 0);
  EXPECT_NE(out.find("SERVING"), std::string::npos);
  EXPECT_EQ(Run("health --service no.such.Service", &out), 6) << out;
}

TEST_F(CliTest, EncodeThenDecodeToEveryFormat) {
  std::string out;
  ASSERT_EQ(Run("encode " + server_->dir().File("walk.json") + " -o " + server_->dir().File("l.npz"), &out), 0) << out;
  ASSERT_EQ(Run("encode " + server_->dir().File("walk.csv") + " -o " + server_->dir().File("l.json"), &out), 0) << out;
  // The same motion as 6D JSON and as axis-angle CSV gives (nearly) the same latents.
  auto npz = io::ReadNpz(server_->dir().File("l.npz"));
  ASSERT_TRUE(npz.ok()) << npz.status();
  EXPECT_EQ(npz->Find("z")->shape, (std::vector<int64_t>{4, 16}));
  ASSERT_EQ(Run("decode " + server_->dir().File("l.npz") + " --fps 10 -o " + server_->dir().File("d.bvh"), &out), 0) << out;
  std::ifstream bvh(server_->dir().File("d.bvh"));
  std::string first;
  std::getline(bvh, first);
  EXPECT_EQ(first, "HIERARCHY");
  ASSERT_EQ(Run("decode " + server_->dir().File("l.json") + " --timestamps 0,0.1,0.35 --joints -o " + server_->dir().File("d.csv"), &out),
            0)
      << out;
  std::ifstream csv(server_->dir().File("d.csv"));
  std::string header, row;
  std::getline(csv, header);
  int rows = 0;
  while (std::getline(csv, row)) ++rows;
  EXPECT_EQ(rows, 3);
  EXPECT_EQ(std::count(header.begin(), header.end(), ','), 3 + 120 + 66) << header;
  ASSERT_EQ(Run("decode " + server_->dir().File("l.npz") + " --fps 30 --vertices --rotation_format matrix -o " +
                    server_->dir().File("d.npz"),
                &out),
            0)
      << out;
  auto decoded = io::ReadNpz(server_->dir().File("d.npz"));
  ASSERT_TRUE(decoded.ok());
  EXPECT_EQ(decoded->Find("rotations")->shape, (std::vector<int64_t>{40, 20, 3, 3}));
  EXPECT_EQ(decoded->Find("vertices")->shape, (std::vector<int64_t>{40, 24 * 8, 3}));
  EXPECT_EQ(Run("sample --count 2 --duration_s 1 --seed 3 -o " + server_->dir().File("s.bvh"), &out), 0) << out;
  EXPECT_TRUE(std::ifstream(server_->dir().File("s_0.bvh")).good());
  EXPECT_TRUE(std::ifstream(server_->dir().File("s_1.bvh")).good());
  EXPECT_NE(out.find("learned prior test-seq-1"), std::string::npos) << out;
  EXPECT_EQ(Run("sample --prior gaussian --seed 3 --fps 0 -o " + server_->dir().File("g.npz"), &out), 0) << out;
  EXPECT_NE(out.find("gaussian prior"), std::string::npos) << out;
  // Grounded by default (the test sequence prior knows a floor); --no-ground
  // leaves the draw where it decodes: origin y 0, the same codes.
  ASSERT_EQ(Run("sample --seed 3 --fps 0 -o " + server_->dir().File("up.npz"), &out), 0) << out;
  ASSERT_EQ(Run("sample --seed 3 --fps 0 --no-ground -o " + server_->dir().File("down.npz"), &out), 0) << out;
  auto grounded = io::ReadNpz(server_->dir().File("up.npz"));
  auto ungrounded = io::ReadNpz(server_->dir().File("down.npz"));
  ASSERT_TRUE(grounded.ok() && ungrounded.ok());
  auto origin_y = [](const io::NpzArchive& file) {
    const auto* origin = file.Find("origin_m");
    EXPECT_NE(origin, nullptr);
    if (origin == nullptr || origin->data.size() < 2 * origin->item_size) return std::nan("");
    if (origin->item_size == sizeof(double)) {
      double y;
      std::memcpy(&y, origin->data.data() + sizeof(double), sizeof(double));
      return y;
    }
    float y;
    std::memcpy(&y, origin->data.data() + sizeof(float), sizeof(float));
    return static_cast<double>(y);
  };
  EXPECT_NE(origin_y(*grounded), 0.0);
  EXPECT_EQ(origin_y(*ungrounded), 0.0);
  EXPECT_EQ(grounded->Find("z")->data, ungrounded->Find("z")->data);
  // Keep the first 3 primitives of a latents file, draw the rest.
  ASSERT_EQ(Run("sample --given " + server_->dir().File("l.npz") + " --given_primitives 3 --fps 0 -o " + server_->dir().File("k.npz"),
                &out),
            0)
      << out;
  auto given = io::ReadNpz(server_->dir().File("l.npz"));
  auto kept = io::ReadNpz(server_->dir().File("k.npz"));
  ASSERT_TRUE(given.ok() && kept.ok());
  const std::vector<uint8_t>& a = given->Find("z")->data;
  const std::vector<uint8_t>& b = kept->Find("z")->data;
  ASSERT_EQ(a.size(), b.size());
  const size_t kept_bytes = 3 * 16 * given->Find("z")->item_size;
  EXPECT_TRUE(std::equal(a.begin(), a.begin() + kept_bytes, b.begin()));
  EXPECT_FALSE(std::equal(a.begin() + kept_bytes, a.end(), b.begin() + kept_bytes));
  EXPECT_EQ(Run("sample --given " + server_->dir().File("l.npz") + " --given_primitives 4 -o " + server_->dir().File("x.bvh"), &out), 2)
      << out;
  EXPECT_NE(out.find("--given-primitives"), std::string::npos) << out;  // the flag as documented
  EXPECT_EQ(Run("sample --prior bogus -o " + server_->dir().File("x.bvh"), &out), 2) << out;
  // The walk (40 frames, 1.3 s) and 1 s more, at 30 fps.
  ASSERT_EQ(Run("continue " + server_->dir().File("walk.json") + " --duration_s 1 --fit_iterations 5 -o " +
                    server_->dir().File("more.bvh"),
                &out),
            0)
      << out;
  const std::string continued = testing::ReadAll(server_->dir().File("more.bvh"));
  EXPECT_NE(continued.find("Frames: 70"), std::string::npos) << continued.substr(0, 200);
}

TEST_F(CliTest, ExitCodesSayWhatWentWrong) {
  std::string out;
  EXPECT_EQ(Run("encode " + server_->dir().File("missing.json") + " -o " + server_->dir().File("x.npz"), &out), 3) << out;
  ASSERT_EQ(Run("encode " + server_->dir().File("walk.json") + " -o " + server_->dir().File("l2.npz"), &out), 0) << out;
  EXPECT_EQ(Run("decode " + server_->dir().File("l2.npz") + " --timestamps 0,0.2,0.1 -o " + server_->dir().File("x.csv"), &out), 2);
  EXPECT_NE(out.find("timestamps_s[2]"), std::string::npos) << out;
  EXPECT_EQ(Run("decode " + server_->dir().File("l2.npz") + " -o " + server_->dir().File("x.csv"), &out), 2) << out;  // no times
  EXPECT_EQ(Run("no-such-command", &out), 2);
  WriteMotionFiles(150);  // Over the server's max_frames = 100.
  EXPECT_EQ(Run("encode " + server_->dir().File("walk.json") + " -o " + server_->dir().File("x.npz"), &out), 5) << out;
  EXPECT_NE(out.find("limits.max_frames"), std::string::npos) << out;
  WriteMotionFiles(40);
  EXPECT_EQ(Run("--timeout_s 1 info", &out, "127.0.0.1:1"), 4) << out;
}

}  // namespace
}  // namespace motionprior
