// `motionprior complete --batch DIR` against a real server: one job per clip
// (.npz files and folders of .xyz frames), the results written per clip, the
// summary and exit status; a second run finds the same jobs (no new ones) and
// fetches only the results not written; a clip that does not load fails on its
// own; a full queue (capacity 1 here) holds submissions back instead of
// failing them; clear errors for a missing, empty or clip-less folder.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/io/point_cloud_files.h"
#include "tests/server/job_test_support.h"
#include "tests/server/tiny_prior_server.h"
#include "tests/support/test_support.h"

namespace motionprior {
namespace {

namespace fs = std::filesystem;

class BatchCompleteTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    testing::TinyPriorServerOptions options = testing::JobServerOptions();
    options.config.completion.queue_capacity = 1;  // a batch of 3 is larger than the queue
    options.config.completion.max_iterations = 1000000;  // a job that runs until cancelled
    auto server = testing::TinyPriorServer::Start(options);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = server->release();
  }
  static void TearDownTestSuite() { delete server_; }

  static std::string File(const std::string& name) { return server_->dir().File(name); }

  // Clip `seed` as DIR/NAME.npz.
  static void WriteNpzClip(const std::string& dir, const std::string& name, uint64_t seed) {
    auto clouds = testing::MakeTestClouds(server_->runtime(),
                                          {.frames = 5, .fps = 10, .points_per_frame = 40, .seed = seed});
    ASSERT_TRUE(clouds.ok()) << clouds.status();
    fs::create_directories(File(dir));
    ASSERT_TRUE(io::WritePointCloudsNpz(File(dir + "/" + name + ".npz"), *clouds).ok());
  }
  // Clip `seed` as DIR/NAME/frame_K.xyz with a timestamps.txt.
  static void WriteXyzClip(const std::string& dir, const std::string& name, uint64_t seed) {
    auto clouds = testing::MakeTestClouds(server_->runtime(),
                                          {.frames = 5, .fps = 10, .points_per_frame = 40, .seed = seed});
    ASSERT_TRUE(clouds.ok()) << clouds.status();
    const std::string folder = File(dir + "/" + name);
    fs::create_directories(folder);
    std::ofstream times(folder + "/timestamps.txt");
    for (size_t f = 0; f < clouds->size(); ++f) {
      const std::string frame = "frame_" + std::to_string(f) + ".xyz";
      std::ofstream xyz(folder + "/" + frame);
      xyz.precision(9);
      const std::vector<float>& p = (*clouds)[f].points_m;
      for (size_t i = 0; i < p.size(); i += 3) xyz << p[i] << " " << p[i + 1] << " " << p[i + 2] << "\n";
      times << frame << " " << (*clouds)[f].timestamp_s << "\n";
    }
  }

  // Runs the CLI in the test folder; its exit code, stdout and stderr.
  static int Run(const std::string& args, std::string* out = nullptr, std::string* err = nullptr) {
    const int code = testing::RunShell("cd " + server_->dir().path() + " && " + MOTIONPRIOR_CLI_BINARY +
                                       " --target " + server_->target() + " " + args + " > cli.out 2> cli.err");
    if (out != nullptr) *out = testing::ReadAll(File("cli.out"));
    if (err != nullptr) *err = testing::ReadAll(File("cli.err"));
    if (std::getenv("BATCH_COMPLETE_TEST_VERBOSE") != nullptr) {  // what the CLI said, to look at
      std::fprintf(stderr, "$ motionprior %s  -> exit %d\n%s%s", args.c_str(), code,
                   testing::ReadAll(File("cli.out")).c_str(), testing::ReadAll(File("cli.err")).c_str());
    }
    return code;
  }

  static int CountJobs() {
    std::string out;
    EXPECT_EQ(Run("--json jobs list --all", &out), 0) << out;
    return static_cast<int>(nlohmann::json::parse(out).size());
  }

  // label -> job id of a batch manifest.
  static std::map<std::string, std::string> ManifestJobs(const std::string& path) {
    const nlohmann::json manifest = nlohmann::json::parse(testing::ReadAll(File(path)));
    std::map<std::string, std::string> jobs;
    for (const auto& [label, entry] : manifest.at("clips").items()) jobs[label] = entry.at("job_id");
    return jobs;
  }

  static testing::TinyPriorServer* server_;
};

testing::TinyPriorServer* BatchCompleteTest::server_ = nullptr;

// A few iterations: every job takes well under a second on the tiny prior.
constexpr char kFast[] = " --iterations 3 --patience 3";

TEST_F(BatchCompleteTest, CompletesEveryClipAndASecondRunMakesNoNewJobs) {
  WriteNpzClip("takes", "walk", 1);
  WriteNpzClip("takes", "run", 2);
  WriteXyzClip("takes", "jump", 3);
  std::string out, err;
  ASSERT_EQ(Run(std::string("complete --batch takes --wait -o completed") + kFast, &out, &err), 0) << out << err;
  EXPECT_NE(out.find("3 clips: 3 succeeded, 0 failed, 0 cancelled"), std::string::npos) << out;
  EXPECT_NE(err.find("batch 3/3 done (3 succeeded, 0 failed)"), std::string::npos) << err;
  for (const char* label : {"walk", "run", "jump"}) {
    const std::string bvh = File(std::string("completed/") + label + ".completed.bvh");
    EXPECT_NE(testing::ReadAll(bvh).find("HIERARCHY"), std::string::npos) << bvh << "\n" << err;
    EXPECT_NE(err.find(std::string("SUCCEEDED  ") + label + "  job-"), std::string::npos) << err;
  }
  const std::map<std::string, std::string> jobs = ManifestJobs("takes/.motionprior-batch.json");
  ASSERT_EQ(jobs.size(), 3u);
  std::string named;
  ASSERT_EQ(Run("--json jobs get " + jobs.at("jump"), &named), 0) << named;
  EXPECT_EQ(nlohmann::json::parse(named)["name"], "jump");

  // Again, with one result removed: the same jobs, that result fetched again.
  const int before = CountJobs();
  fs::remove(File("completed/run.completed.bvh"));
  ASSERT_EQ(Run(std::string("complete --batch takes --wait -o completed") + kFast, &out, &err), 0) << out << err;
  EXPECT_NE(out.find("3 succeeded"), std::string::npos) << out;
  EXPECT_EQ(CountJobs(), before);
  EXPECT_EQ(ManifestJobs("takes/.motionprior-batch.json"), jobs);
  EXPECT_TRUE(fs::exists(File("completed/run.completed.bvh"))) << err;

  // Without the manifest the server still knows the jobs by their request ids.
  fs::remove(File("takes/.motionprior-batch.json"));
  ASSERT_EQ(Run(std::string("complete --batch takes") + kFast, &out, &err), 0) << out << err;
  EXPECT_NE(out.find("walk\t" + jobs.at("walk") + "\tSUCCEEDED"), std::string::npos) << out;
  EXPECT_EQ(CountJobs(), before);
  EXPECT_EQ(ManifestJobs("takes/.motionprior-batch.json"), jobs);
}

TEST_F(BatchCompleteTest, ABrokenClipFailsAndTheOthersSucceed) {
  WriteNpzClip("mixed", "good", 4);
  WriteXyzClip("mixed", "scan", 5);
  std::ofstream(File("mixed/broken.npz")) << "this is not an npz file";
  std::string out, err;
  // Without -o the results go next to the clips.
  EXPECT_EQ(Run(std::string("complete --batch mixed --wait --output-format npz") + kFast, &out, &err), 7)
      << out << err;
  EXPECT_NE(out.find("3 clips: 2 succeeded, 1 failed, 0 cancelled"), std::string::npos) << out;
  EXPECT_NE(out.find("failed    broken ("), std::string::npos) << out;
  EXPECT_NE(out.find("broken.npz"), std::string::npos) << out;
  EXPECT_NE(err.find("FAILED     broken (broken.npz)"), std::string::npos) << err;
  EXPECT_TRUE(fs::exists(File("mixed/good.completed.npz"))) << err;
  EXPECT_TRUE(fs::exists(File("mixed/scan.completed.npz"))) << err;
  // The outputs are not clips of the next run.
  EXPECT_EQ(Run(std::string("complete --batch mixed --wait --output-format npz") + kFast, &out, &err), 7)
      << out << err;
  EXPECT_NE(out.find("3 clips: 2 succeeded, 1 failed"), std::string::npos) << out;
}

TEST_F(BatchCompleteTest, AFullQueueHoldsSubmissionsBack) {
  WriteNpzClip("clips", "blocker", 6);
  std::string blocker, out, err;
  ASSERT_EQ(Run("complete clips/blocker.npz --iterations 1000000 --patience 1000000", &blocker), 0) << blocker;
  while (!blocker.empty() && blocker.back() == '\n') blocker.pop_back();
  for (int i = 0; i < 200; ++i) {  // until it runs: the queue (capacity 1) is then empty
    ASSERT_EQ(Run("--json jobs get " + blocker, &out), 0) << out;
    if (nlohmann::json::parse(out)["state"] == "RUNNING") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  fs::remove(File("clips/blocker.npz"));
  WriteNpzClip("queued", "q1", 7);
  WriteNpzClip("queued", "q2", 8);
  WriteNpzClip("queued", "q3", 9);
  // One job fits in the queue; the others wait for space until the timeout.
  EXPECT_EQ(Run(std::string("complete --batch queued --wait-timeout-s 2") + kFast, &out, &err), 4) << out << err;
  EXPECT_NE(err.find("queue is full"), std::string::npos) << err;
  EXPECT_NE(err.find("2 of 3 clips not submitted"), std::string::npos) << err;
  const std::map<std::string, std::string> first = ManifestJobs("queued/.motionprior-batch.json");
  ASSERT_FALSE(first.at("q1").empty());
  EXPECT_TRUE(first.at("q2").empty());

  ASSERT_EQ(Run("jobs cancel " + blocker + " --wait", &out), 0) << out;
  ASSERT_EQ(Run(std::string("complete --batch queued --wait -o queued_out") + kFast, &out, &err), 0) << out << err;
  EXPECT_NE(out.find("3 clips: 3 succeeded"), std::string::npos) << out;
  EXPECT_EQ(ManifestJobs("queued/.motionprior-batch.json").at("q1"), first.at("q1"));
  for (const char* label : {"q1", "q2", "q3"}) {
    EXPECT_TRUE(fs::exists(File(std::string("queued_out/") + label + ".completed.bvh"))) << label << "\n" << err;
  }
}

TEST_F(BatchCompleteTest, ACancelledJobStaysUnlessRetried) {
  WriteNpzClip("retry", "long", 10);
  const std::string kLong = " --iterations 1000000 --patience 1000000";
  std::string out, err;
  ASSERT_EQ(Run("complete --batch retry" + kLong, &out, &err), 0) << out << err;
  const std::string first = ManifestJobs("retry/.motionprior-batch.json").at("long");
  ASSERT_EQ(Run("jobs cancel " + first + " --wait", &out), 0) << out;
  EXPECT_EQ(Run("complete --batch retry --wait" + kLong, &out, &err), 8) << out << err;
  EXPECT_NE(out.find("1 clip: 0 succeeded, 0 failed, 1 cancelled"), std::string::npos) << out;
  EXPECT_EQ(ManifestJobs("retry/.motionprior-batch.json").at("long"), first);
  // --retry-failed: a new job (still running at the timeout).
  EXPECT_EQ(Run("complete --batch retry --wait --retry-failed --wait-timeout-s 0.5" + kLong, &out, &err), 4)
      << out << err;
  const std::string second = ManifestJobs("retry/.motionprior-batch.json").at("long");
  EXPECT_NE(second, first);
  EXPECT_NE(err.find("submitting it again (--retry-failed)"), std::string::npos) << err;
  // Resumed without the flag: that new job, not the cancelled one.
  EXPECT_EQ(Run("complete --batch retry" + kLong, &out, &err), 0) << out << err;
  EXPECT_NE(out.find("long\t" + second), std::string::npos) << out;
  ASSERT_EQ(Run("jobs cancel " + second + " --wait", &out), 0) << out;
}

TEST_F(BatchCompleteTest, MissingEmptyOrClipLessFolders) {
  std::string out, err;
  EXPECT_EQ(Run("complete --batch nowhere --wait", &out, &err), 3) << err;
  EXPECT_NE(err.find("nowhere: no such folder"), std::string::npos) << err;
  fs::create_directories(File("empty"));
  EXPECT_EQ(Run("complete --batch empty", &out, &err), 2) << err;
  EXPECT_NE(err.find("empty: the folder is empty"), std::string::npos) << err;
  std::ofstream(File("empty/notes.txt")) << "no clips here\n";
  EXPECT_EQ(Run("complete --batch empty", &out, &err), 2) << err;
  EXPECT_NE(err.find("empty: no clips in the folder"), std::string::npos) << err;
  EXPECT_EQ(Run("complete clouds.npz --batch empty", &out, &err), 2) << err;  // INPUT or --batch
}

}  // namespace
}  // namespace motionprior
