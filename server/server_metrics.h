// File: server_metrics.h
//
// What motionprior-server exposes to Prometheus (docs/api.md, "Metrics"):
//   grpc_server_started_total{grpc_service,grpc_method}         calls begun
//   grpc_server_handled_total{grpc_service,grpc_method,grpc_code} calls ended, by status code
//   grpc_server_handling_seconds{grpc_service,grpc_method}      latency histogram
//   grpc_server_in_flight{grpc_service,grpc_method}             calls running now
//   motionprior_work_running{size} / motionprior_work_waiting{size}   the WorkLimiter (small, large)
//   motionprior_work_slots{size}                                its capacity
//   motionprior_completion_jobs{state}                          queued and running jobs now
//   motionprior_completion_jobs_finished_total{state}           SUCCEEDED, FAILED, CANCELLED
//   motionprior_completion_job_run_seconds{state}               each finished job's run time
//   motionprior_completion_job_queue_wait_seconds               how long jobs waited to start
//   motionprior_model_info{model_version,sequence_prior_version,body_model}  1 once loaded
//   motionprior_model_loaded                                    0 while loading, then 1
//   process_cpu_seconds_total, process_resident_memory_bytes, process_virtual_memory_bytes,
//   process_start_time_seconds, process_open_fds, process_max_fds, process_threads
// The grpc_* names and labels are those of the go-grpc-prometheus and Java
// gRPC exporters, so existing dashboards and alerts read them as they are.
#ifndef MOTIONPRIOR_SERVER_SERVER_METRICS_H_
#define MOTIONPRIOR_SERVER_SERVER_METRICS_H_

#include <string>

#include "motionprior/v1/motion_prior.pb.h"
#include "server/job_manager.h"
#include "server/metrics_registry.h"
#include "server/work_limiter.h"

namespace motionprior::server {

class ServerMetrics {
 public:
  ServerMetrics();

  MetricsRegistry& registry() { return registry_; }
  std::string Render() const { return registry_.Render(); }

  // An RPC's {grpc_service, grpc_method} labels from gRPC's
  // "/package.Service/Method"; methods of services this server does not
  // offer are service "unknown", so a client cannot grow the label set
  // without bound.
  static LabelValues RpcLabels(const std::string& full_method);
  // The RPC hooks (rpc_metrics_interceptor.h), with RpcLabels' labels.
  void RpcStarted(const LabelValues& rpc);
  void RpcFinished(const LabelValues& rpc, int grpc_code, double seconds);

  // Reads the limiter's and the manager's state at every scrape; both must
  // outlive every later Render.
  void Watch(const WorkLimiter* limiter, const JobManager* jobs);
  // A job that reached a final state (JobManagerOptions::on_end).
  void JobEnded(const v1::Job& job);
  void ModelLoaded(const std::string& model_version, const std::string& sequence_prior_version,
                   const std::string& body_model);

 private:
  MetricsRegistry registry_;
  CounterFamily* started_;
  CounterFamily* handled_;
  HistogramFamily* handling_seconds_;
  GaugeFamily* in_flight_;
  CounterFamily* jobs_finished_;
  HistogramFamily* job_run_seconds_;
  HistogramFamily* job_queue_wait_seconds_;
  GaugeFamily* model_info_;
  GaugeFamily* model_loaded_;
};

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_SERVER_METRICS_H_
