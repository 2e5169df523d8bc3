// File: job_output.h
//
// How the `motionprior` CLI shows completion jobs: JSON (--json), one-line
// summaries for `jobs list`, a detailed block for `jobs get`, and the
// progress bar `complete --wait` draws from WatchJob updates; what to fetch
// and write of a succeeded job's result (complete --wait, jobs result,
// complete --batch).
#ifndef MOTIONPRIOR_CLIENT_CLI_JOB_OUTPUT_H_
#define MOTIONPRIOR_CLIENT_CLI_JOB_OUTPUT_H_

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "client/jobs.h"
#include "client/motionprior_client.h"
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

// What to do with a succeeded job's result (the flags of complete --wait and
// jobs result): the decoded motion to `output` (.bvh, .csv, .npz, .json; its
// extension picks the format), the latents to `latents_output`.
struct ResultArgs {
  std::string output, latents_output, timestamps, timestamps_file, rotation_format = "6d";
  double fps = 0;
  bool joints = false, vertices = false;
};

// The timestamps of --timestamps / --timestamps-file (empty with --fps).
// `required`: exactly one of the three must be given, else at most one.
absl::StatusOr<std::vector<double>> TimestampsFromFlags(double fps, const std::string& timestamps,
                                                        const std::string& timestamps_file, bool required);

// The outputs a decode to `output` asks for (BVH text when it ends in .bvh).
client::DecodeOutputs OutputsFor(const std::string& output, bool joints, bool vertices,
                                 client::RotationFormat format);

// Fetches job `job_id`'s result (decoded at a.fps, 30 fps by default, or at
// a.timestamps when a.output is set) and writes a.output and a.latents_output.
// FAILED_PRECONDITION for a job that has not succeeded.
absl::StatusOr<client::JobResult> FetchJobResult(const client::MotionPriorClient& client, const std::string& job_id,
                                                 const ResultArgs& a);

}  // namespace motionprior::cli

#endif  // MOTIONPRIOR_CLIENT_CLI_JOB_OUTPUT_H_
