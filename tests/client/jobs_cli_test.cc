// `motionprior complete` and `motionprior jobs ...` against a real server:
// point-cloud files in (.npz, a folder of .xyz with timestamps.txt), progress
// on stderr, the result written like `decode` writes it, and the exit codes
// (0 ok, 2 invalid, 3 not found, 4 still running at the timeout, 7 failed,
// 8 cancelled).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "core/io/npz.h"
#include "core/io/point_cloud_files.h"
#include "core/model/prior_runtime.h"
#include "server/server.h"
#include "tests/server/job_test_support.h"
#include "tests/server/tiny_prior_server.h"
#include "tests/support/test_support.h"

namespace motionprior {
namespace {

class JobsCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    testing::TinyPriorServerOptions options;
    options.config.completion.init_encoder = "";
    options.config.completion.max_iterations = 1000000;
    auto server = testing::TinyPriorServer::Start(options);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = server->release();
    auto clouds = testing::MakeTestClouds(server_->runtime(), {.frames = 6, .fps = 10, .points_per_frame = 60});
    ASSERT_TRUE(clouds.ok()) << clouds.status();
    ASSERT_TRUE(io::WritePointCloudsNpz(server_->dir().File("clouds.npz"), *clouds).ok());
    // The same clouds as a folder of .xyz files with a timestamps.txt.
    std::filesystem::create_directories(server_->dir().File("scans"));
    std::ofstream times(server_->dir().File("scans/timestamps.txt"));
    for (size_t f = 0; f < clouds->size(); ++f) {
      const std::string name = "frame_" + std::to_string(f) + ".xyz";
      std::ofstream xyz(server_->dir().File("scans/" + name));
      xyz.precision(9);
      const std::vector<float>& p = (*clouds)[f].points_m;
      for (size_t i = 0; i < p.size(); i += 3) xyz << p[i] << " " << p[i + 1] << " " << p[i + 2] << "\n";
      times << name << " " << (*clouds)[f].timestamp_s << "\n";
    }
  }
  static void TearDownTestSuite() {
    delete server_;
  }

  // Runs the CLI in the test folder; returns its exit code, stdout in *out.
  static int Run(const std::string& args, std::string* out = nullptr, std::string* err = nullptr) {
    const int code = testing::RunShell("cd " + server_->dir().path() + " && " + MOTIONPRIOR_CLI_BINARY +
                                       " --target " + server_->target() + " " + args +
                                       " > cli.out 2> cli.err");
    if (out != nullptr) *out = testing::ReadAll(server_->dir().File("cli.out"));
    if (err != nullptr) *err = testing::ReadAll(server_->dir().File("cli.err"));
    return code;
  }
  static std::string Trim(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    return s;
  }

  static testing::TinyPriorServer* server_;
};

testing::TinyPriorServer* JobsCliTest::server_ = nullptr;

TEST_F(JobsCliTest, CompleteWaitShowsProgressAndWritesTheResult) {
  std::string out, err;
  // --patience 20: no plateau can end 20 iterations early.
  ASSERT_EQ(Run("complete clouds.npz --iterations 20 --patience 20 --fps 30 --wait -o walk.bvh"
                " --latents walk_latents.npz",
                &out, &err),
            0)
      << out << err;
  EXPECT_NE(err.find("RUNNING"), std::string::npos) << err;    // the progress bar
  EXPECT_NE(err.find("SUCCEEDED"), std::string::npos) << err;
  EXPECT_NE(out.find("after 20 iterations"), std::string::npos) << out;
  EXPECT_NE(out.find("16 frames -> walk.bvh"), std::string::npos) << out;  // floor(0.5 * 30) + 1
  EXPECT_NE(testing::ReadAll(server_->dir().File("walk.bvh")).find("HIERARCHY"), std::string::npos);
  absl::StatusOr<io::NpzArchive> latents = io::ReadNpz(server_->dir().File("walk_latents.npz"));
  ASSERT_TRUE(latents.ok()) << latents.status();
  EXPECT_NE(latents->Find("z"), nullptr);

  // A folder of .xyz files with timestamps.txt; without -o the result is <input>.completed.bvh.
  ASSERT_EQ(Run("complete scans --iterations 5 --wait", &out, &err), 0) << out << err;
  EXPECT_TRUE(std::filesystem::exists(server_->dir().File("scans.completed.bvh"))) << out << err;
}

TEST_F(JobsCliTest, SubmitThenListGetWaitResult) {
  std::string id;
  ASSERT_EQ(Run("complete clouds.npz --iterations 10 --name cli-job --starts 2 --finalists 2 --chamfer_vertices 500 --per_frame_start",
                &id),
            0)
      << id;
  id = Trim(id);
  EXPECT_EQ(id.rfind("job-", 0), 0u) << id;
  std::string out;
  ASSERT_EQ(Run("jobs wait " + id + " --wait_timeout_s 60", &out), 0) << out;
  EXPECT_NE(out.find("SUCCEEDED"), std::string::npos) << out;
  ASSERT_EQ(Run("--json jobs get " + id, &out), 0) << out;
  const nlohmann::json job = nlohmann::json::parse(out);
  EXPECT_EQ(job["state"], "SUCCEEDED");
  EXPECT_EQ(job["name"], "cli-job");
  EXPECT_EQ(job["num_frames"], 6);
  EXPECT_EQ(job["summary"]["iterations"], 10);
  EXPECT_EQ(job["summary"]["starts_tried"], 3);  // --starts 2 and --per_frame_start went with the job
  // --finalists 2 gave three full fits of at most 10 iterations each, where one ran 10.
  EXPECT_GT(job["progress"]["max_iterations"].get<int64_t>(), 10);
  ASSERT_EQ(Run("--json jobs list --state succeeded --all", &out), 0) << out;
  bool listed = false;
  for (const nlohmann::json& j : nlohmann::json::parse(out)) listed |= j["job_id"] == id;
  EXPECT_TRUE(listed) << out;
  ASSERT_EQ(Run("jobs list --state cancelled", &out), 0);
  EXPECT_EQ(out.find(id), std::string::npos);
  ASSERT_EQ(Run("jobs result " + id + " --timestamps 0,0.25,0.5 -o poses.csv", &out), 0) << out;
  EXPECT_NE(out.find("3 frames -> poses.csv"), std::string::npos) << out;
  ASSERT_EQ(Run("jobs info", &out), 0) << out;
  EXPECT_NE(out.find("init encoder: none"), std::string::npos) << out;
  EXPECT_NE(out.find("iterations with the per-frame start"), std::string::npos) << out;
  EXPECT_NE(out.find("up to 1 segment repair\n"), std::string::npos) << out;

  // The server's default start is on; --no-per-frame-start turns it off for one job.
  std::string off;
  ASSERT_EQ(Run("complete clouds.npz --iterations 10 --starts 2 --no-per-frame-start", &off), 0) << off;
  off = Trim(off);
  ASSERT_EQ(Run("jobs wait " + off + " --wait_timeout_s 60", &out), 0) << out;
  ASSERT_EQ(Run("--json jobs get " + off, &out), 0) << out;
  EXPECT_EQ(nlohmann::json::parse(out)["summary"]["starts_tried"], 2) << out;
  // Both at once is refused before anything is sent.
  std::string err;
  EXPECT_NE(Run("complete clouds.npz --per-frame-start --no-per-frame-start", &out, &err), 0) << out;
  EXPECT_NE((out + err).find("excludes"), std::string::npos) << out << err;
}

TEST_F(JobsCliTest, ExitCodesForRunningCancelledMissingAndBadInput) {
  std::string id, out, err;
  ASSERT_EQ(Run("complete clouds.npz --iterations 1000000 --patience 1000000", &id), 0) << id;
  id = Trim(id);
  EXPECT_EQ(Run("jobs wait " + id + " --wait_timeout_s 0.5", &out, &err), 4) << out << err;  // still running
  EXPECT_NE(err.find("DEADLINE_EXCEEDED"), std::string::npos) << err;
  ASSERT_EQ(Run("jobs cancel " + id + " --wait", &out), 0) << out;
  EXPECT_NE(out.find("CANCELLED"), std::string::npos) << out;
  EXPECT_EQ(Run("jobs wait " + id, &out), 8) << out;
  EXPECT_EQ(Run("jobs result " + id + " -o x.bvh", &out, &err), 8) << out << err;
  EXPECT_EQ(Run("jobs get job-0123456789abcdef", &out, &err), 3) << out << err;
  EXPECT_EQ(Run("complete missing.npz", &out, &err), 3) << err;
  std::filesystem::create_directories(server_->dir().File("one"));
  std::ofstream(server_->dir().File("one/a.xyz")) << "0 0 0\n1 nan 1\n";
  EXPECT_EQ(Run("complete one --input-fps 10", &out, &err), 2) << err;
  EXPECT_NE(err.find("a.xyz:2: y is not a finite number"), std::string::npos) << err;
  EXPECT_EQ(Run("complete clouds.npz -o x.bvh", &out, &err), 2) << err;  // -o needs --wait
  // The server refuses an option out of range, naming it.
  EXPECT_EQ(Run("complete clouds.npz --starts 12", &out, &err), 2) << err;
  EXPECT_NE(err.find("options.starts: must be in 1..8"), std::string::npos) << err;
}

}  // namespace
}  // namespace motionprior
