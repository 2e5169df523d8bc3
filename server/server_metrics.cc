#include "server/server_metrics.h"

#include <grpcpp/support/status.h>

#include <array>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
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

// "/pkg.Service/Method" -> {"pkg.Service", "Method"}.
LabelValues ServiceAndMethod(const std::string& full_method) {
  const size_t slash = full_method.find('/', 1);
  if (full_method.size() < 3 || full_method[0] != '/' || slash == std::string::npos) return {"unknown", "unknown"};
  std::string service = full_method.substr(1, slash - 1);
  for (const char* prefix : kKnownServicePrefixes) {
    if (absl::StartsWith(service, prefix)) return {std::move(service), full_method.substr(slash + 1)};
  }
  return {"unknown", "unknown"};
}

const char* CodeName(int code) {
  static constexpr std::array<const char*, 17> kNames = {
      "OK",        "CANCELLED",         "UNKNOWN",          "INVALID_ARGUMENT", "DEADLINE_EXCEEDED", "NOT_FOUND",
      "ALREADY_EXISTS", "PERMISSION_DENIED", "RESOURCE_EXHAUSTED", "FAILED_PRECONDITION", "ABORTED",
      "OUT_OF_RANGE", "UNIMPLEMENTED", "INTERNAL", "UNAVAILABLE", "DATA_LOSS", "UNAUTHENTICATED"};
  return code >= 0 && code < static_cast<int>(kNames.size()) ? kNames[code] : "UNKNOWN";
}

}  // namespace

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
  registry_.AddCallback("process_cpu_seconds_total", "User and system CPU time, seconds.", {}, "counter", [] {
    std::optional<ProcessStats> s = ReadProcessStats();
    return s ? std::vector<std::pair<LabelValues, double>>{{{}, s->cpu_seconds}}
             : std::vector<std::pair<LabelValues, double>>{};
  });
  struct ProcessGauge {
    const char* name;
    const char* help;
    double (*read)(const ProcessStats&);
  };
  for (const ProcessGauge& g : std::initializer_list<ProcessGauge>{
           {"process_resident_memory_bytes", "Resident memory, bytes.",
            [](const ProcessStats& s) { return s.resident_bytes; }},
           {"process_virtual_memory_bytes", "Virtual memory, bytes.",
            [](const ProcessStats& s) { return s.virtual_bytes; }},
           {"process_start_time_seconds", "Start time of the process, seconds since the Unix epoch.",
            [](const ProcessStats& s) { return s.start_time_s; }},
           {"process_open_fds", "Open file descriptors.",
            [](const ProcessStats& s) { return static_cast<double>(s.open_fds); }},
           {"process_max_fds", "The limit of open file descriptors.",
            [](const ProcessStats& s) { return static_cast<double>(s.max_fds); }},
           {"process_threads", "OS threads.", [](const ProcessStats& s) { return static_cast<double>(s.threads); }},
       }) {
    registry_.AddCallback(g.name, g.help, {}, "gauge", [read = g.read] {
      std::optional<ProcessStats> s = ReadProcessStats();
      return s ? std::vector<std::pair<LabelValues, double>>{{{}, read(*s)}}
               : std::vector<std::pair<LabelValues, double>>{};
    });
  }
}

void ServerMetrics::RpcStarted(const std::string& full_method) {
  const LabelValues labels = ServiceAndMethod(full_method);
  started_->Increment(labels);
  in_flight_->Add(labels, 1);
}

void ServerMetrics::RpcFinished(const std::string& full_method, int grpc_code, double seconds) {
  const LabelValues labels = ServiceAndMethod(full_method);
  in_flight_->Add(labels, -1);
  handling_seconds_->Observe(labels, seconds);
  handled_->Increment({labels[0], labels[1], CodeName(grpc_code)});
}

void ServerMetrics::Watch(const WorkLimiter* limiter, const JobManager* jobs) {
  registry_.AddCallback("motionprior_work_running", "Calls doing tensor work now, by size (work_limiter.h).",
                        {"size"}, "gauge", [limiter] {
                          const WorkLoad load = limiter->Load();
                          return std::vector<std::pair<LabelValues, double>>{{{"small"}, load.small_running},
                                                                             {{"large"}, load.large_running}};
                        });
  registry_.AddCallback("motionprior_work_waiting", "Calls waiting for a work slot, by size.", {"size"}, "gauge",
                        [limiter] {
                          const WorkLoad load = limiter->Load();
                          return std::vector<std::pair<LabelValues, double>>{{{"small"}, load.small_waiting},
                                                                             {{"large"}, load.large_waiting}};
                        });
  registry_.AddCallback("motionprior_work_slots", "Work slots: all workers, and those large calls may hold.",
                        {"size"}, "gauge", [limiter] {
                          return std::vector<std::pair<LabelValues, double>>{
                              {{"all"}, limiter->workers()}, {{"large"}, limiter->large_workers()}};
                        });
  registry_.AddCallback("motionprior_completion_jobs", "Completion jobs queued and running now.", {"state"}, "gauge",
                        [jobs] {
                          const JobCounts counts = jobs->Counts();
                          return std::vector<std::pair<LabelValues, double>>{{{"QUEUED"}, counts.queued},
                                                                             {{"RUNNING"}, counts.running}};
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
