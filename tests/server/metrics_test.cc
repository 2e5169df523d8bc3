// The Prometheus endpoint: the text exposition of the registry, the small
// HTTP server that serves it, and a real server with the tiny prior whose
// counters move with real calls, scraped over loopback.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <string>
#include <thread>

#include "client/motionprior_client.h"
#include "server/metrics_http_server.h"
#include "server/metrics_registry.h"
#include "tests/server/job_test_support.h"
#include "tests/server/raw_call.h"
#include "tests/server/tiny_prior_server.h"

namespace motionprior {
namespace {

namespace cl = ::motionprior::client;
using server::MetricsRegistry;

// Sends `request` to 127.0.0.1:port and returns everything the server
// answered before it closed the connection ("" when it could not connect).
std::string HttpExchange(int port, const std::string& request) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
    close(fd);
    return "";
  }
  if (!request.empty()) send(fd, request.data(), request.size(), MSG_NOSIGNAL);
  std::string answer;
  char buffer[4096];
  for (ssize_t n; (n = recv(fd, buffer, sizeof(buffer), 0)) > 0;) answer.append(buffer, static_cast<size_t>(n));
  close(fd);
  return answer;
}

std::string Get(int port, const std::string& path) {
  return HttpExchange(port, "GET " + path + " HTTP/1.1\r\nHost: localhost\r\n\r\n");
}

// The page of a 200 answer, without the status line and headers.
std::string Scrape(int port) {
  const std::string answer = Get(port, "/metrics");
  EXPECT_EQ(answer.rfind("HTTP/1.1 200 OK\r\n", 0), 0u) << answer.substr(0, 200);
  const size_t body = answer.find("\r\n\r\n");
  return body == std::string::npos ? "" : answer.substr(body + 4);
}

// The value of the sample line that starts with `series` ("name{labels}"),
// or -1 when the page has none.
double SampleValue(const std::string& page, const std::string& series) {
  size_t at = 0;
  while ((at = page.find(series + " ", at)) != std::string::npos) {
    if (at == 0 || page[at - 1] == '\n') return std::stod(page.substr(at + series.size() + 1));
    at += series.size();
  }
  return -1;
}

TEST(MetricsRegistryTest, RendersTheTextExpositionFormat) {
  MetricsRegistry registry;
  auto* calls = registry.AddCounter("calls_total", "Calls.", {"method", "code"});
  calls->Increment({"Decode", "OK"});
  calls->Increment({"Decode", "OK"}, 2);
  calls->Increment({"Encode", "INVALID_ARGUMENT"});
  auto* latency = registry.AddHistogram("latency_seconds", "Latency.", {"method"}, {0.1, 1});
  latency->Observe({"Decode"}, 0.05);
  latency->Observe({"Decode"}, 0.5);
  latency->Observe({"Decode"}, 7);
  auto* loaded = registry.AddGauge("loaded", "Loaded.");
  registry.AddCallback("queue", "Queue.", {"state"}, "gauge", [] {
    return std::vector<std::pair<server::LabelValues, double>>{{{"QUEUED"}, 3}};
  });
  loaded->Set({}, 1);
  EXPECT_EQ(registry.Render(),
            "# HELP calls_total Calls.\n# TYPE calls_total counter\n"
            "calls_total{method=\"Decode\",code=\"OK\"} 3\n"
            "calls_total{method=\"Encode\",code=\"INVALID_ARGUMENT\"} 1\n"
            "# HELP latency_seconds Latency.\n# TYPE latency_seconds histogram\n"
            "latency_seconds_bucket{method=\"Decode\",le=\"0.1\"} 1\n"
            "latency_seconds_bucket{method=\"Decode\",le=\"1\"} 2\n"
            "latency_seconds_bucket{method=\"Decode\",le=\"+Inf\"} 3\n"
            "latency_seconds_sum{method=\"Decode\"} 7.55\n"
            "latency_seconds_count{method=\"Decode\"} 3\n"
            "# HELP loaded Loaded.\n# TYPE loaded gauge\nloaded 1\n"
            "# HELP queue Queue.\n# TYPE queue gauge\nqueue{state=\"QUEUED\"} 3\n");
  EXPECT_EQ(server::EscapeLabelValue("a\"b\\c\nd"), "a\\\"b\\\\c\\nd");
  EXPECT_EQ(server::FormatMetricValue(0.0025), "0.0025");
  EXPECT_EQ(std::stod(server::FormatMetricValue(1.0 / 3.0)), 1.0 / 3.0);  // round-trips
  EXPECT_THROW(calls->Increment({"Decode"}), std::logic_error);
  EXPECT_THROW(registry.AddGauge("loaded", "Again."), std::logic_error);
}

TEST(MetricsHttpServerTest, AnswersGetMetricsAndRefusesTheRest) {
  int renders = 0;
  auto http = server::MetricsHttpServer::Start({.address = "127.0.0.1:0", .io_timeout_s = 0.3}, [&renders] {
    ++renders;
    return std::string("up 1\n");
  });
  ASSERT_TRUE(http.ok()) << http.status();
  const int port = (*http)->port();
  ASSERT_GT(port, 0);
  const std::string ok = Get(port, "/metrics");
  EXPECT_EQ(ok.rfind("HTTP/1.1 200 OK\r\n", 0), 0u) << ok;
  EXPECT_NE(ok.find("Content-Type: text/plain; version=0.0.4"), std::string::npos);
  EXPECT_NE(ok.find("\r\n\r\nup 1\n"), std::string::npos);
  EXPECT_EQ(renders, 1);
  EXPECT_EQ(Get(port, "/metrics?name[]=up").rfind("HTTP/1.1 200", 0), 0u);
  EXPECT_EQ(Get(port, "/elsewhere").rfind("HTTP/1.1 404", 0), 0u);
  EXPECT_EQ(HttpExchange(port, "POST /metrics HTTP/1.1\r\n\r\n").rfind("HTTP/1.1 405", 0), 0u);
  EXPECT_EQ(HttpExchange(port, "hello\r\n\r\n").rfind("HTTP/1.1 400", 0), 0u);
  EXPECT_EQ(HttpExchange(port, std::string(20000, 'x')).rfind("HTTP/1.1 431", 0), 0u);
  // A client that connects and says nothing is dropped after the timeout;
  // the next scrape is answered.
  std::thread silent([port] { EXPECT_EQ(HttpExchange(port, ""), ""); });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(Get(port, "/metrics").rfind("HTTP/1.1 200", 0), 0u);
  silent.join();
}

TEST(MetricsHttpServerTest, ABadAddressIsAClearError) {
  for (const char* address : {"no-port", "127.0.0.1:99999", "[::1:80"}) {
    auto http = server::MetricsHttpServer::Start({.address = address}, [] { return std::string(); });
    ASSERT_FALSE(http.ok()) << address;
    EXPECT_NE(http.status().message().find("metrics_address"), std::string::npos) << http.status();
  }
}

TEST(ServerMetricsTest, CountersMoveWithRealCalls) {
  testing::TinyPriorServerOptions options = testing::JobServerOptions();
  options.config.metrics_address = "127.0.0.1:0";
  auto started = testing::TinyPriorServer::Start(options);
  ASSERT_TRUE(started.ok()) << started.status();
  testing::TinyPriorServer& fixture = **started;
  const int port = fixture.server().metrics_port();
  ASSERT_GT(port, 0);
  cl::ClientOptions client_options;
  client_options.target = fixture.target();
  client_options.max_attempts = 1;
  auto client = cl::MotionPriorClient::Connect(client_options);
  ASSERT_TRUE(client.ok());

  const std::string info_ok =
      "grpc_server_handled_total{grpc_service=\"motionprior.v1.MotionPrior\",grpc_method=\"GetModelInfo\","
      "grpc_code=\"OK\"}";
  const std::string sample_bad =
      "grpc_server_handled_total{grpc_service=\"motionprior.v1.MotionPrior\",grpc_method=\"Sample\","
      "grpc_code=\"INVALID_ARGUMENT\"}";
  const std::string info_latency =
      "grpc_server_handling_seconds_count{grpc_service=\"motionprior.v1.MotionPrior\",grpc_method=\"GetModelInfo\"}";
  const std::string succeeded = "motionprior_completion_jobs_finished_total{state=\"SUCCEEDED\"}";
  std::string before = Scrape(port);
  EXPECT_EQ(SampleValue(before, info_ok), -1);
  EXPECT_EQ(SampleValue(before, "motionprior_model_loaded"), 1);
  EXPECT_NE(before.find("motionprior_model_info{model_version=\"" + fixture.runtime().metadata().model_version),
            std::string::npos);
  EXPECT_GT(SampleValue(before, "process_resident_memory_bytes"), 1e6);
  EXPECT_GT(SampleValue(before, "process_cpu_seconds_total"), 0);
  EXPECT_EQ(SampleValue(before, "motionprior_work_slots{size=\"all\"}"), 1);

  for (int i = 0; i < 3; ++i) ASSERT_TRUE((*client)->GetModelInfo().ok());
  // Bytes that do not parse: counted with the status the client gets
  // (INVALID_ARGUMENT from UnparsableRequestInterceptor, not gRPC's INTERNAL).
  EXPECT_EQ(testing::RawCall(fixture.port(), "/motionprior.v1.MotionPrior/Encode", {"\xff\xff\xff\xff\x0f"}).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_FALSE((*client)->Sample({.count = 0}).ok());
  auto clouds = testing::MakeTestClouds(fixture.runtime(), {.frames = 4, .points_per_frame = 50});
  ASSERT_TRUE(clouds.ok());
  auto job = (*client)->Complete({.frames = *clouds, .options = {.max_iterations = 2}});
  ASSERT_TRUE(job.ok()) << job.status();
  auto done = (*client)->WaitJob(job->job_id, {.timeout_s = 60});
  ASSERT_TRUE(done.ok()) << done.status();
  ASSERT_EQ(done->state, cl::JobState::kSucceeded);

  const std::string after = Scrape(port);
  EXPECT_EQ(SampleValue(after, info_ok), 3);
  EXPECT_EQ(SampleValue(after, info_latency), 3);
  EXPECT_EQ(SampleValue(after, sample_bad), 1);
  EXPECT_EQ(SampleValue(after, "grpc_server_handled_total{grpc_service=\"motionprior.v1.MotionPrior\","
                               "grpc_method=\"Encode\",grpc_code=\"INVALID_ARGUMENT\"}"),
            1);
  EXPECT_EQ(SampleValue(after, succeeded), 1);
  EXPECT_EQ(SampleValue(after, "motionprior_completion_job_run_seconds_count{state=\"SUCCEEDED\"}"), 1);
  EXPECT_EQ(SampleValue(after, "motionprior_completion_jobs{state=\"QUEUED\"}"), 0);
  EXPECT_EQ(SampleValue(after,
                        "grpc_server_in_flight{grpc_service=\"motionprior.v1.MotionPrior\",grpc_method=\"GetModelInfo\"}"),
            0);
  // The shipped Grafana dashboard asks only for metrics the server has.
  std::ifstream dashboard_file(std::string(MOTIONPRIOR_SOURCE_DIR) + "/deploy/grafana/motionprior.json");
  ASSERT_TRUE(dashboard_file.good());
  const nlohmann::json dashboard = nlohmann::json::parse(dashboard_file);
  const std::regex metric_name(R"((grpc_server|motionprior|process)_[a-z_]+)");
  int queried = 0;
  for (const nlohmann::json& panel : dashboard.at("panels")) {
    for (const nlohmann::json& target : panel.at("targets")) {
      const std::string expr = target.at("expr").get<std::string>();
      for (std::sregex_iterator it(expr.begin(), expr.end(), metric_name), end; it != end; ++it) {
        std::string name = it->str();
        const std::string bucket = "_bucket";  // A histogram's series; its TYPE line names the family.
        if (name.size() > bucket.size() && name.compare(name.size() - bucket.size(), bucket.size(), bucket) == 0) {
          name.resize(name.size() - bucket.size());
        }
        EXPECT_NE(after.find("# TYPE " + name + " "), std::string::npos) << panel.at("title") << ": " << name;
        ++queried;
      }
    }
  }
  EXPECT_GT(queried, 10);
  // Every sample line parses as name{labels} value.
  const std::regex sample(R"(^[a-zA-Z_:][a-zA-Z0-9_:]*(\{[^}]*\})? (-?[0-9.e+-]+|\+Inf|NaN)$)");
  size_t start = 0;
  for (size_t end; (end = after.find('\n', start)) != std::string::npos; start = end + 1) {
    const std::string line = after.substr(start, end - start);
    if (line.empty() || line[0] == '#') continue;
    EXPECT_TRUE(std::regex_match(line, sample)) << line;
  }
}

}  // namespace
}  // namespace motionprior
