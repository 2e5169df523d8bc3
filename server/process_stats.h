// File: process_stats.h
//
// This process's CPU time, memory, threads and file descriptors, read from
// /proc (Linux), for the standard Prometheus process_* metrics.
#ifndef MOTIONPRIOR_SERVER_PROCESS_STATS_H_
#define MOTIONPRIOR_SERVER_PROCESS_STATS_H_

#include <cstdint>
#include <optional>

namespace motionprior::server {

struct ProcessStats {
  double cpu_seconds = 0.0;  // user + system
  double resident_bytes = 0.0;
  double virtual_bytes = 0.0;
  double start_time_s = 0.0;  // since the Unix epoch
  int64_t threads = 0;
  int64_t open_fds = 0;
  int64_t max_fds = 0;
};

// nullopt where /proc cannot be read (not Linux, or a sandbox without it).
std::optional<ProcessStats> ReadProcessStats();

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_PROCESS_STATS_H_
