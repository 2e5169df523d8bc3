// File: job_output.h
//
// How the `motionprior` CLI shows completion jobs: JSON (--json), one-line
// summaries for `jobs list`, a detailed block for `jobs get`, and the
// progress bar `complete --wait` draws from WatchJob updates.
#ifndef MOTIONPRIOR_CLIENT_CLI_JOB_OUTPUT_H_
#define MOTIONPRIOR_CLIENT_CLI_JOB_OUTPUT_H_

#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "client/jobs.h"

namespace motionprior::cli {

nlohmann::json JobToJson(const client::Job& job);
nlohmann::json CompletionInfoToJson(const client::CompletionInfo& info);

// "job-3f9c…  SUCCEEDED  40 frames  40000 points  100 it  23.1 mm  name"
std::string JobLine(const client::Job& job);
// Several lines: times, input, progress, summary, error.
std::string JobDetails(const client::Job& job);

// Redraws one line on a terminal ("\r"), or prints a line per state change
// and per 10 % elsewhere (logs, pipes).
class ProgressBar {
 public:
  explicit ProgressBar(std::FILE* out);
  void Update(const client::Job& job);
  // Ends the line.
  void Done();

 private:
  std::FILE* out_;
  bool terminal_;
  client::JobState last_state_ = client::JobState::kUnspecified;
  int last_decile_ = -1;
  bool drawn_ = false;
};

}  // namespace motionprior::cli

#endif  // MOTIONPRIOR_CLIENT_CLI_JOB_OUTPUT_H_
