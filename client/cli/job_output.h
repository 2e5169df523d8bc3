// File: job_output.h
//
// How the `motionprior` CLI shows completion jobs: JSON (--json), one-line
// summaries for `jobs list`, a detailed block for `jobs get`, and the
// progress bar `complete --wait` draws from WatchJob updates.
#ifndef MOTIONPRIOR_CLIENT_CLI_JOB_OUTPUT_H_
#define MOTIONPRIOR_CLIENT_CLI_JOB_OUTPUT_H_

#include <string>

#include <nlohmann/json.hpp>

#include "client/jobs.h"
#include "tools/support/program.h"

namespace motionprior::cli {

nlohmann::json JobToJson(const client::Job& job);
nlohmann::json CompletionInfoToJson(const client::CompletionInfo& info);

// "job-3f9c…  SUCCEEDED  40 frames  40000 points  100 it  23.1 mm  name"
std::string JobLine(const client::Job& job);
// Several lines: times, input, progress, summary, error.
std::string JobDetails(const client::Job& job);

// One WatchJob update on the progress line: the job's fraction, its state as
// the label (a change of state is a new line in a log), and iteration, loss,
// Chamfer and time left while it runs.
void DrawJobProgress(const client::Job& job, program::ProgressBar* bar);

}  // namespace motionprior::cli

#endif  // MOTIONPRIOR_CLIENT_CLI_JOB_OUTPUT_H_
