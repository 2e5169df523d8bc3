#include "server/server_metrics.h"

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "server/process_stats.h"

namespace motionprior::server {
namespace {

// Seconds: Decode answers in milliseconds, refining Encodes and uploads in
// seconds, Wait / Watch calls last up to their deadline.
const std::vector<double> kRpcBounds = {0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25,
                                        0.5,   1,      2.5,   5,    10,    30,   60,  300};
// Completion runs take seconds to minutes.
const std::vector<double> kJobBounds = {0.5, 1, 2, 5, 10, 20, 30, 60, 120, 300, 600, 1800, 3600};

// The services whose methods get their own labels (anything else: "unknown").
constexpr std::array<const char*, 4> kKnownServicePrefixes = {"motionprior.v1.", "grpc.health.v1.",
                                                              "grpc.reflection.v1.", "grpc.reflection.v1alpha."};

// The samples of a one-label family with two label values.
std::vector<std::pair<LabelValues, double>> TwoSamples(const char* a, int a_value, const char* b, int b_value) {
  return {{{a}, static_cast<double>(a_value)}, {{b}, static_cast<double>(b_value)}};
}

// The standard process_* metrics, all from one reading of /proc per scrape.
class ProcessFamily final : public MetricFamily {
 public:
  ProcessFamily() : MetricFamily("process", "", {}) {}

  void Render(std::string* out) const override {
    const std::optional<ProcessStats> s = ReadProcessStats();
    if (!s) return;  // No /proc: no process metrics, rather than zeros.
    const std::tuple<const char*, const char*, const char*, double> metrics[] = {
        {"process_cpu_seconds_total", "counter", "User and system CPU time, seconds.", s->cpu_seconds},
        {"process_resident_memory_bytes", "gauge", "Resident memory, bytes.", s->resident_bytes},
        {"process_virtual_memory_bytes", "gauge", "Virtual memory, bytes.", s->virtual_bytes},
        {"process_start_time_seconds", "gauge", "Start time of the process, seconds since the Unix epoch.",
         s->start_time_s},
        {"process_open_fds", "gauge", "Open file descriptors.", static_cast<double>(s->open_fds)},
        {"process_max_fds", "gauge", "The limit of open file descriptors.", static_cast<double>(s->max_fds)},
        {"process_threads", "gauge", "OS threads.", static_cast<double>(s->threads)},
    };
    for (const auto& [name, type, help, value] : metrics) {
      absl::StrAppend(out, "# HELP ", name, " ", help, "\n# TYPE ", name, " ", type, "\n", name, " ",
                      FormatMetricValue(value), "\n");
    }
  }
};

}  // namespace

LabelValues ServerMetrics::RpcLabels(const std::string& full_method) {
  const size_t slash = full_method.find('/', 1);
  if (full_method.size() < 3 || full_method[0] != '/' || slash == std::string::npos) return {"unknown", "unknown"};
  std::string service = full_method.substr(1, slash - 1);
  for (const char* prefix : kKnownServicePrefixes) {
    if (absl::StartsWith(service, prefix)) return {std::move(service), full_method.substr(slash + 1)};
  }
  return {"unknown", "unknown"};
}

ServerMetrics::ServerMetrics() {
  started_ = registry_.AddCounter("grpc_server_started_total", "RPCs started on the server.",
                                  {"grpc_service", "grpc_method"});
  handled_ = registry_.AddCounter("grpc_server_handled_total", "RPCs completed on the server, by status code.",
                                  {"grpc_service", "grpc_method", "grpc_code"});
  handling_seconds_ = registry_.AddHistogram("grpc_server_handling_seconds",
                                             "Time from the start of an RPC to its status, seconds.",
                                             {"grpc_service", "grpc_method"}, kRpcBounds);
  in_flight_ = registry_.AddGauge("grpc_server_in_flight", "RPCs running now.", {"grpc_service", "grpc_method"});
  jobs_finished_ = registry_.AddCounter("motionprior_completion_jobs_finished_total",
                                        "Completion jobs that reached a final state, by state.", {"state"});
  job_run_seconds_ = registry_.AddHistogram("motionprior_completion_job_run_seconds",
                                            "Run time of finished completion jobs (start to end), seconds.",
                                            {"state"}, kJobBounds);
  job_queue_wait_seconds_ = registry_.AddHistogram(
      "motionprior_completion_job_queue_wait_seconds", "Seconds finished jobs waited in the queue before their run.",
      {}, kJobBounds);
  model_info_ = registry_.AddGauge("motionprior_model_info", "The loaded prior (1), labelled with its versions.",
                                   {"model_version", "sequence_prior_version", "body_model"});
  model_loaded_ = registry_.AddGauge("motionprior_model_loaded", "1 once the prior is loaded and served.");
  registry_.AddFamily(std::make_unique<ProcessFamily>());
}

void ServerMetrics::RpcStarted(const LabelValues& rpc) {
  started_->Increment(rpc);
  in_flight_->Add(rpc, 1);
}

void ServerMetrics::RpcFinished(const LabelValues& rpc, int grpc_code, double seconds) {
  in_flight_->Add(rpc, -1);
  handling_seconds_->Observe(rpc, seconds);
  // gRPC's codes are absl's, number for number.
  const std::string code = absl::StatusCodeToString(static_cast<absl::StatusCode>(grpc_code));
  handled_->Increment({rpc[0], rpc[1], code.empty() ? "UNKNOWN" : code});
}

void ServerMetrics::Watch(const WorkLimiter* limiter, const JobManager* jobs) {
  registry_.AddCallback("motionprior_work_running", "Calls doing tensor work now, by size (work_limiter.h).",
                        {"size"}, "gauge", [limiter] {
                          const WorkLoad load = limiter->Load();
                          return TwoSamples("small", load.small_running, "large", load.large_running);
                        });
  registry_.AddCallback("motionprior_work_waiting", "Calls waiting for a work slot, by size.", {"size"}, "gauge",
                        [limiter] {
                          const WorkLoad load = limiter->Load();
                          return TwoSamples("small", load.small_waiting, "large", load.large_waiting);
                        });
  registry_.AddCallback("motionprior_work_slots", "Work slots: all workers, and those large calls may hold.",
                        {"size"}, "gauge",
                        [limiter] { return TwoSamples("all", limiter->workers(), "large", limiter->large_workers()); });
  registry_.AddCallback("motionprior_completion_jobs",
                        "Completion jobs queued (over all replicas with a shared store) and running here now.",
                        {"state"}, "gauge",
                        [jobs] {
                          const JobCounts counts = jobs->Counts();
                          return TwoSamples("QUEUED", counts.queued, "RUNNING", counts.running);
                        });
}

void ServerMetrics::JobEnded(const v1::Job& job) {
  const std::string state = v1::JobState_Name(job.state()).substr(sizeof("JOB_STATE_") - 1);
  jobs_finished_->Increment({state});
  if (job.start_time_s() > 0 && job.end_time_s() >= job.start_time_s()) {
    job_run_seconds_->Observe({state}, job.end_time_s() - job.start_time_s());
  }
  if (job.start_time_s() > 0) job_queue_wait_seconds_->Observe({}, job.queue_wait_s());
}

void ServerMetrics::ModelLoaded(const std::string& model_version, const std::string& sequence_prior_version,
                                const std::string& body_model) {
  model_info_->Set({model_version, sequence_prior_version, body_model}, 1);
  model_loaded_->Set({}, 1);
}

}  // namespace motionprior::server
