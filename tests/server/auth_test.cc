// Bearer tokens, scopes and job owners (server/token_auth.h): the token
// file's parser, the authenticator, and a real server with the tiny prior
// over loopback, called by the client library with and without tokens.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <fstream>
#include <memory>
#include <string>

#include "client/motionprior_client.h"
#include "grpc/reflection/v1/reflection.grpc.pb.h"
#include "server/token_auth.h"
#include "tests/server/job_test_support.h"
#include "tests/server/tiny_prior_server.h"
#include "tests/support/test_support.h"

namespace motionprior {
namespace {

namespace cl = ::motionprior::client;
using server::Principal;
using server::Scope;
using server::TokenAuthenticator;

// The test tokens and their SHA-256 digests, computed by the system's
// sha256sum (`printf %s alice-secret-1 | sha256sum`), not by the code under test.
constexpr char kAliceToken[] = "alice-secret-1";
constexpr char kBobToken[] = "bob-secret-2";
constexpr char kReaderToken[] = "reader-secret-3";
constexpr char kAdminToken[] = "admin-secret-4";
constexpr char kAliceDigest[] = "sha256:097dc248eabfe172d083ee0f6a865ba18532cf4308c6109b4c059bc61755dfbc";
constexpr char kBobDigest[] = "sha256:a68ab6dd53781f068ce2bd33b894c3479e3bd8869ccb29b772c5f50ae9449078";
constexpr char kReaderDigest[] = "sha256:d7db60b89acdb5df709525af26c5e97803593aa45ca5ad81e566ce2c8516f884";
constexpr char kAdminDigest[] = "sha256:d9b8366e193d9971ee9cab69277710008f225a68f4a533ad677ad1ea3be586a0";

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::trunc) << text;
}

std::string Line(const std::string& digest, const std::string& principal, const std::string& scopes) {
  return digest + " " + principal + " " + scopes + "\n";
}

std::string AllTokens() {
  return "# principals of the auth test\n" + Line(kAliceDigest, "alice", "read,submit") +
         Line(kBobDigest, "bob", "read,submit") + Line(kReaderDigest, "reader", "read") +
         Line(kAdminDigest, "ops", "read,submit,admin");
}

TEST(TokenFileTest, ParsesCommentsBlankLinesAndScopes) {
  auto entries = server::ParseTokenFile(
      "# a comment\n\n  " + std::string(kAliceDigest) + "  alice  read,submit  \n", "tokens");
  ASSERT_TRUE(entries.ok()) << entries.status();
  ASSERT_EQ(entries->size(), 1u);
  const Principal& alice = (*entries)[0].principal;
  EXPECT_EQ(alice.name, "alice");
  EXPECT_TRUE(alice.Has(Scope::kRead));
  EXPECT_TRUE(alice.Has(Scope::kSubmit));
  EXPECT_FALSE(alice.Has(Scope::kAdmin));
  EXPECT_TRUE(alice.MaySee("alice"));
  EXPECT_FALSE(alice.MaySee("bob"));
}

TEST(TokenFileTest, RejectsMalformedLinesNamingTheLine) {
  const std::string digest = kAliceDigest;
  for (const auto& [text, expected] : std::vector<std::pair<std::string, std::string>>{
           {"\n" + digest + " alice\n", "tokens:2: 2 fields"},
           {digest.substr(0, 70) + " alice read\n", "tokens:1: the first field is not a SHA-256 digest"},
           {"md5:" + digest.substr(7) + " alice read\n", "tokens:1: the first field is not a SHA-256 digest"},
           {digest + " alice write\n", "tokens:1: unknown scope \"write\""},
           {digest + " alice read\n" + digest + " bob read\n", "tokens:2: the same token is listed twice"},
       }) {
    auto entries = server::ParseTokenFile(text, "tokens");
    ASSERT_FALSE(entries.ok()) << text;
    EXPECT_EQ(entries.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(entries.status().message().find(expected), std::string::npos) << entries.status();
  }
}

TEST(TokenAuthenticatorTest, ChecksTokenThenScopeAndReloadRevokes) {
  testing::TempDir dir;
  const std::string path = dir.File("tokens");
  WriteFile(path, AllTokens());
  auto auth = TokenAuthenticator::FromFile(path);
  ASSERT_TRUE(auth.ok()) << auth.status();
  auto authorize = [&](const std::string* value, Scope scope) { return (*auth)->Authorize(value, scope); };
  const std::string alice = std::string("Bearer ") + kAliceToken;
  const std::string reader = std::string("Bearer ") + kReaderToken;
  const std::string wrong = "Bearer not-a-token";
  const std::string basic = std::string("Basic ") + kAliceToken;

  EXPECT_EQ(authorize(nullptr, Scope::kRead).status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(authorize(&wrong, Scope::kRead).status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(authorize(&basic, Scope::kRead).status().code(), absl::StatusCode::kUnauthenticated);
  ASSERT_TRUE(authorize(&alice, Scope::kSubmit).ok());
  EXPECT_EQ(authorize(&alice, Scope::kSubmit)->name, "alice");
  EXPECT_EQ(authorize(&alice, Scope::kAdmin).status().code(), absl::StatusCode::kPermissionDenied);
  EXPECT_TRUE(authorize(&reader, Scope::kRead).ok());
  absl::Status denied = authorize(&reader, Scope::kSubmit).status();
  EXPECT_EQ(denied.code(), absl::StatusCode::kPermissionDenied);
  EXPECT_NE(denied.message().find("\"submit\""), std::string::npos) << denied;

  // A file that no longer parses keeps the tokens in force.
  WriteFile(path, "garbage\n");
  EXPECT_FALSE((*auth)->Reload().ok());
  EXPECT_TRUE(authorize(&alice, Scope::kRead).ok());
  // Alice's line removed: her token is refused from the next call on.
  WriteFile(path, Line(kReaderDigest, "reader", "read"));
  ASSERT_TRUE((*auth)->Reload().ok());
  EXPECT_EQ(authorize(&alice, Scope::kRead).status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_TRUE(authorize(&reader, Scope::kRead).ok());
}

TEST(TokenAuthenticatorTest, WithoutATokenFileEveryCallerMayDoEverything) {
  TokenAuthenticator open;
  EXPECT_FALSE(open.enabled());
  auto caller = open.Authorize(nullptr, Scope::kAdmin);
  ASSERT_TRUE(caller.ok());
  EXPECT_EQ(caller->name, "");
}

TEST(TokenAuthenticatorTest, AMissingTokenFileIsAnError) {
  auto auth = TokenAuthenticator::FromFile("/nonexistent/tokens");
  EXPECT_EQ(auth.status().code(), absl::StatusCode::kNotFound);
}

class AuthServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tokens_dir_ = new testing::TempDir();
    WriteFile(tokens_dir_->File("tokens"), AllTokens());
    testing::TinyPriorServerOptions options = testing::JobServerOptions();
    options.config.token_file = tokens_dir_->File("tokens");
    auto started = testing::TinyPriorServer::Start(options);
    ASSERT_TRUE(started.ok()) << started.status();
    server_ = started->release();
  }
  static void TearDownTestSuite() {
    delete server_;
    delete tokens_dir_;
  }

  static std::unique_ptr<cl::MotionPriorClient> Client(const std::string& token) {
    cl::ClientOptions options;
    options.target = server_->target();
    options.bearer_token = token;
    options.max_attempts = 1;
    options.timeout_s = 20;
    auto client = cl::MotionPriorClient::Connect(options);
    EXPECT_TRUE(client.ok()) << client.status();
    return std::move(*client);
  }

  static cl::Job Submit(const cl::MotionPriorClient& client, const std::string& request_id) {
    auto clouds = testing::MakeTestClouds(server_->runtime(), {.frames = 4, .points_per_frame = 50});
    EXPECT_TRUE(clouds.ok()) << clouds.status();
    auto job = client.Complete({.frames = *clouds, .options = {.max_iterations = 2}, .request_id = request_id});
    EXPECT_TRUE(job.ok()) << job.status();
    return *job;
  }

  static testing::TempDir* tokens_dir_;
  static testing::TinyPriorServer* server_;
};

testing::TempDir* AuthServerTest::tokens_dir_ = nullptr;
testing::TinyPriorServer* AuthServerTest::server_ = nullptr;

TEST_F(AuthServerTest, EveryRpcButHealthNeedsAValidToken) {
  for (const std::string& token : {std::string(), std::string("wrong-token")}) {
    auto client = Client(token);
    EXPECT_EQ(client->GetModelInfo().status().code(), absl::StatusCode::kUnauthenticated) << token;
    EXPECT_EQ(client->ListJobs().status().code(), absl::StatusCode::kUnauthenticated) << token;
    EXPECT_EQ(client->GetJob("job-0000000000000000").status().code(), absl::StatusCode::kUnauthenticated);
    EXPECT_EQ(client->GetCompletionInfo().status().code(), absl::StatusCode::kUnauthenticated);
    EXPECT_EQ(client->Sample({.count = 1, .duration_s = 1.0}).status().code(), absl::StatusCode::kUnauthenticated);
    auto health = client->Health();
    ASSERT_TRUE(health.ok()) << health.status();
    EXPECT_EQ(*health, cl::HealthStatus::kServing);
  }
  // Reflection too: it tells what the server offers.
  auto channel = grpc::CreateChannel(server_->target(), grpc::InsecureChannelCredentials());
  auto stub = grpc::reflection::v1::ServerReflection::NewStub(channel);
  grpc::ClientContext context;
  auto stream = stub->ServerReflectionInfo(&context);
  grpc::reflection::v1::ServerReflectionRequest request;
  request.set_list_services("");
  stream->Write(request);
  stream->WritesDone();
  grpc::reflection::v1::ServerReflectionResponse response;
  while (stream->Read(&response)) {
  }
  EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::UNAUTHENTICATED);

  auto alice = Client(kAliceToken);
  auto info = alice->GetModelInfo();
  ASSERT_TRUE(info.ok()) << info.status();
}

TEST_F(AuthServerTest, AReadOnlyTokenCannotSubmitOrSeeJobs) {
  auto reader = Client(kReaderToken);
  EXPECT_TRUE(reader->GetModelInfo().ok());
  EXPECT_TRUE(reader->GetCompletionInfo().ok());
  auto clouds = testing::MakeTestClouds(server_->runtime(), {.frames = 4, .points_per_frame = 50});
  ASSERT_TRUE(clouds.ok());
  absl::Status denied = reader->Complete({.frames = *clouds}).status();
  EXPECT_EQ(denied.code(), absl::StatusCode::kPermissionDenied) << denied;
  EXPECT_EQ(reader->ListJobs().status().code(), absl::StatusCode::kPermissionDenied);
}

TEST_F(AuthServerTest, OneTokenCannotReachAnotherTokensJob) {
  auto alice = Client(kAliceToken);
  auto bob = Client(kBobToken);
  auto admin = Client(kAdminToken);
  const cl::Job job = Submit(*alice, "shared-request-id");
  EXPECT_EQ(job.owner, "alice");

  // Bob: the job does not exist for him, whatever he asks.
  EXPECT_EQ(bob->GetJob(job.job_id).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(bob->WaitJob(job.job_id, {.timeout_s = 5}).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(bob->CancelJob(job.job_id).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(bob->GetJobResult(job.job_id).status().code(), absl::StatusCode::kNotFound);
  auto bobs = bob->ListJobs();
  ASSERT_TRUE(bobs.ok()) << bobs.status();
  for (const cl::Job& listed : bobs->jobs) EXPECT_NE(listed.job_id, job.job_id);
  // The same request id is Bob's own: a job of his, not Alice's back.
  const cl::Job bobs_job = Submit(*bob, "shared-request-id");
  EXPECT_NE(bobs_job.job_id, job.job_id);
  EXPECT_EQ(bobs_job.owner, "bob");

  // Alice sees hers, waits for it and fetches its result.
  auto alices = alice->ListJobs();
  ASSERT_TRUE(alices.ok());
  bool listed = false;
  for (const cl::Job& j : alices->jobs) {
    EXPECT_EQ(j.owner, "alice");
    listed = listed || j.job_id == job.job_id;
  }
  EXPECT_TRUE(listed);
  auto waited = alice->WaitJob(job.job_id, {.timeout_s = 60});
  ASSERT_TRUE(waited.ok()) << waited.status();
  EXPECT_EQ(waited->state, cl::JobState::kSucceeded);
  EXPECT_TRUE(alice->GetJobResult(job.job_id).ok());

  // An admin sees every job.
  EXPECT_TRUE(admin->GetJob(job.job_id).ok());
  EXPECT_TRUE(admin->GetJob(bobs_job.job_id).ok());
  auto all = admin->ListJobs();
  ASSERT_TRUE(all.ok());
  int found = 0;
  for (const cl::Job& j : all->jobs) found += j.job_id == job.job_id || j.job_id == bobs_job.job_id;
  EXPECT_EQ(found, 2);
}

// Last: it changes the token file the other tests use.
TEST_F(AuthServerTest, ZZARevokedTokenIsRefusedAfterReload) {
  auto bob = Client(kBobToken);
  ASSERT_TRUE(bob->GetModelInfo().ok());
  WriteFile(tokens_dir_->File("tokens"), Line(kAliceDigest, "alice", "read,submit"));
  server_->server().ReloadTokens();
  EXPECT_EQ(bob->GetModelInfo().status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_TRUE(Client(kAliceToken)->GetModelInfo().ok());
  WriteFile(tokens_dir_->File("tokens"), AllTokens());
  server_->server().ReloadTokens();
}

}  // namespace
}  // namespace motionprior
