// TLS and mutual TLS on a real server over loopback, with certificates the
// test makes with openssl (Debian's): who gets through and who does not, and
// the config rules (no plaintext off loopback unless told).
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "client/motionprior_client.h"
#include "server/server.h"
#include "server/server_config.h"
#include "tests/support/test_support.h"

namespace motionprior {
namespace {

namespace cl = motionprior::client;

// A CA, a server certificate for localhost / 127.0.0.1 signed by it, a
// client certificate signed by it, and a second CA that signed nothing here.
class Certificates {
 public:
  Certificates() {
    const std::string d = dir_.path();
    const std::string ec = "-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes";
    const std::string script =
        "set -e; cd '" + d + "'; " +  //
        "openssl req -x509 " + ec + " -days 2 -subj /CN=test-ca -keyout ca.key -out ca.pem; " +
        "openssl req -x509 " + ec + " -days 2 -subj /CN=other-ca -keyout other.key -out other.pem; " +
        "printf 'subjectAltName=DNS:localhost,IP:127.0.0.1\\n' > server.ext; " +
        "openssl req " + ec + " -subj /CN=localhost -keyout server.key -out server.csr; " +
        "openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 -extfile server.ext "
        "-out server.pem; " +
        "openssl req " + ec + " -subj /CN=client -keyout client.key -out client.csr; " +
        "openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 -out client.pem";
    ok_ = testing::RunShellLogged(script, dir_.File("openssl.log"), &log_) == 0;
  }
  bool ok() const { return ok_; }
  const std::string& log() const { return log_; }
  std::string File(const std::string& name) const { return dir_.File(name); }

 private:
  testing::TempDir dir_;
  bool ok_ = false;
  std::string log_;
};

// A server with no model (health answers NOT_SERVING: a call that got
// through the handshake), on an ephemeral loopback port.
std::unique_ptr<server::MotionPriorServer> StartServer(const server::TlsConfig& tls) {
  server::ServerConfig config;
  config.address = "127.0.0.1:0";
  config.log_level = "warn";
  config.tls = tls;
  auto started = server::MotionPriorServer::Start(config);
  EXPECT_TRUE(started.ok()) << started.status();
  return started.ok() ? std::move(*started) : nullptr;
}

// The health call's outcome from a client with `tls`.
absl::StatusOr<cl::HealthStatus> Health(const server::MotionPriorServer& server, const cl::ClientTls& tls) {
  cl::ClientOptions options;
  options.target = "127.0.0.1:" + std::to_string(server.port());
  options.tls = tls;
  options.max_attempts = 1;
  options.timeout_s = 5;
  options.own_connection = true;
  auto client = cl::MotionPriorClient::Connect(options);
  if (!client.ok()) return client.status();
  return (*client)->Health();
}

class TlsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (RunShell("command -v openssl >/dev/null") != 0) GTEST_SKIP() << "openssl is not installed";
    ASSERT_TRUE(certs_.ok()) << certs_.log();
  }
  static int RunShell(const std::string& command) { return testing::RunShell(command); }
  server::TlsConfig ServerTls(bool mutual) const {
    return {certs_.File("server.pem"), certs_.File("server.key"), mutual ? certs_.File("ca.pem") : ""};
  }
  cl::ClientTls ClientTls(const std::string& ca, bool with_certificate) const {
    cl::ClientTls tls;
    tls.enabled = true;
    tls.ca_file = certs_.File(ca);
    if (with_certificate) {
      tls.cert_file = certs_.File("client.pem");
      tls.key_file = certs_.File("client.key");
    }
    return tls;
  }
  Certificates certs_;
};

TEST_F(TlsTest, ATlsServerAnswersClientsThatTrustItsCaOnly) {
  auto server = StartServer(ServerTls(/*mutual=*/false));
  ASSERT_NE(server, nullptr);
  auto trusted = Health(*server, ClientTls("ca.pem", false));
  ASSERT_TRUE(trusted.ok()) << trusted.status();
  EXPECT_EQ(*trusted, cl::HealthStatus::kNotServing);  // no model loaded: through the handshake all the same

  auto plaintext = Health(*server, cl::ClientTls{});
  EXPECT_EQ(plaintext.status().code(), absl::StatusCode::kUnavailable) << plaintext.status();
  auto wrong_ca = Health(*server, ClientTls("other.pem", false));
  EXPECT_EQ(wrong_ca.status().code(), absl::StatusCode::kUnavailable) << wrong_ca.status();
}

TEST_F(TlsTest, MutualTlsWantsAClientCertificateFromItsCa) {
  auto server = StartServer(ServerTls(/*mutual=*/true));
  ASSERT_NE(server, nullptr);
  auto with_certificate = Health(*server, ClientTls("ca.pem", true));
  ASSERT_TRUE(with_certificate.ok()) << with_certificate.status();
  EXPECT_EQ(*with_certificate, cl::HealthStatus::kNotServing);

  auto without = Health(*server, ClientTls("ca.pem", false));
  EXPECT_EQ(without.status().code(), absl::StatusCode::kUnavailable) << without.status();
  // A certificate the server's client CA did not sign: the other CA's own.
  cl::ClientTls foreign = ClientTls("ca.pem", false);
  foreign.cert_file = certs_.File("other.pem");
  foreign.key_file = certs_.File("other.key");
  auto rejected = Health(*server, foreign);
  EXPECT_EQ(rejected.status().code(), absl::StatusCode::kUnavailable) << rejected.status();
}

TEST_F(TlsTest, UnreadableFilesAreNamed) {
  server::ServerConfig config;
  config.address = "127.0.0.1:0";
  config.log_level = "warn";
  config.tls = {certs_.File("missing.pem"), certs_.File("server.key"), ""};
  auto started = server::MotionPriorServer::Start(config);
  ASSERT_FALSE(started.ok());
  EXPECT_NE(started.status().message().find("tls.cert_file"), std::string::npos) << started.status();
  EXPECT_NE(started.status().message().find("missing.pem"), std::string::npos) << started.status();

  cl::ClientOptions options;
  options.tls = ClientTls("missing-ca.pem", false);
  auto client = cl::MotionPriorClient::Connect(options);
  ASSERT_FALSE(client.ok());
  EXPECT_NE(client.status().message().find("tls.ca_file"), std::string::npos) << client.status();
}

TEST(ServerConfigTlsTest, PlaintextOffLoopbackIsRefusedUnlessAllowed) {
  server::ServerConfig config;
  config.address = "0.0.0.0:50051";
  const absl::Status refused = config.Validate();
  EXPECT_EQ(refused.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.message().find("--allow-insecure"), std::string::npos) << refused;
  config.allow_insecure = true;
  EXPECT_TRUE(config.Validate().ok());
  config.allow_insecure = false;
  config.tls = {"server.pem", "server.key", ""};
  EXPECT_TRUE(config.Validate().ok());  // the files are read at start
  config.tls = {"server.pem", "", ""};
  EXPECT_NE(config.Validate().message().find("cert_file and key_file go together"), std::string::npos);
  config.tls = {"", "", "ca.pem"};
  EXPECT_NE(config.Validate().message().find("client_ca_file"), std::string::npos);

  for (const char* loopback : {"127.0.0.1:50051", "localhost:1", "[::1]:50051", "ipv4:127.0.0.2:9", "unix:/tmp/s"}) {
    EXPECT_TRUE(server::IsLoopbackAddress(loopback)) << loopback;
  }
  for (const char* open : {"0.0.0.0:50051", "[::]:50051", "10.0.0.5:50051", "prior.example:443", "ipv6:[::]:1"}) {
    EXPECT_FALSE(server::IsLoopbackAddress(open)) << open;
  }
}

TEST(ServerConfigTlsTest, TheJsonConfigCarriesTls) {
  server::ServerConfig config;
  ASSERT_TRUE(server::ApplyServerConfigJson(
                  R"({"address": "0.0.0.0:6000", "tls": {"cert_file": "a.pem", "key_file": "a.key",
                      "client_ca_file": "ca.pem"}, "allow_insecure": false})",
                  "test", &config)
                  .ok());
  EXPECT_EQ(config.tls.cert_file, "a.pem");
  EXPECT_EQ(config.tls.key_file, "a.key");
  EXPECT_EQ(config.tls.client_ca_file, "ca.pem");
  EXPECT_TRUE(config.Validate().ok());
  const absl::Status typo = server::ApplyServerConfigJson(R"({"tls": {"certfile": "a.pem"}})", "test", &config);
  EXPECT_NE(typo.message().find("unknown key \"certfile\""), std::string::npos) << typo;
}

}  // namespace
}  // namespace motionprior
