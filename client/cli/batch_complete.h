// File: batch_complete.h
//
// `motionprior complete --batch DIR`: every clip in DIR (each *.npz of point
// clouds, each subfolder of .ply / .xyz frames: what `complete INPUT` reads)
// becomes one completion job named after the clip (its label: the file's stem
// or the folder's name).
//
// Idempotent: a job's request_id is "batch-" + a hash of the label, the
// loaded frames and the completion options, so running the same command
// again (after Ctrl-C, a lost connection) gets the jobs already submitted
// back from the server (it deduplicates per owner and request_id) instead of
// new ones. A manifest (DIR/.motionprior-batch.json by default) records each
// label's request id, job id, state, output paths and error; a resumed run
// reads it to follow known jobs without uploading their clips again and to
// skip results already written.
//
// A full server queue (RESOURCE_EXHAUSTED "... queue is full") holds the
// submissions back, retried with a backoff doubling up to max_backoff_s,
// while the jobs already submitted run. With `wait`: one status line over
// all jobs on stderr, a line per job as it ends, each succeeded job's result
// written to OUT/LABEL.completed.FORMAT (OUT: result.output, else DIR), and a
// summary on stdout.
#ifndef MOTIONPRIOR_CLIENT_CLI_BATCH_COMPLETE_H_
#define MOTIONPRIOR_CLIENT_CLI_BATCH_COMPLETE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/cli/job_output.h"
#include "client/jobs.h"
#include "client/motionprior_client.h"

namespace motionprior::cli {

struct BatchCompleteOptions {
  // The folder of clips.
  std::string dir;
  // The manifest file ("": DIR/.motionprior-batch.json).
  std::string manifest;
  // Frame rate of clips without timestamps (as `complete --input-fps`).
  double input_fps = 0.0;
  // Sent with every job (and part of its request id).
  client::CompletionOptions completion;
  // Follow the jobs until they end and write their results.
  bool wait = false;
  // Seconds the whole batch is followed (submissions waiting for queue space
  // included); jobs still running then: exit kExitUnavailable.
  double wait_timeout_s = 3600.0;
  // output / latents_output are folders here ("" output: DIR; "" latents:
  // none); the other fields say how to decode, as for `complete --wait`.
  ResultArgs result;
  // The decoded motion's format: bvh, csv, npz or json.
  std::string output_format = "bvh";
  // A clip whose job FAILED or was CANCELLED gets a new job (a new request
  // id, counted in the manifest) instead of the old one back.
  bool retry_failed = false;
  // Print the manifest as JSON on stdout at the end.
  bool json = false;
  // Seconds between polls of the running jobs.
  double poll_interval_s = 0.5;
  // Queue-full backoff: first wait, and the cap of its doubling; seconds.
  double initial_backoff_s = 1.0;
  double max_backoff_s = 15.0;
};

// One clip of a batch folder.
struct BatchClip {
  std::string label;  // the job's name: file stem or folder name
  std::string path;   // the .npz or the folder
};

// DIR's clips in name order (hidden entries, and outputs of an earlier batch
// such as LABEL.completed.npz / LABEL.latents.npz, left out). NOT_FOUND when
// DIR is missing, INVALID_ARGUMENT when it is not a folder or holds no clip.
absl::StatusOr<std::vector<BatchClip>> FindBatchClips(const std::string& dir);

// "batch-" + 16 hex digits: FNV-1a 64 of the label, the frames and the options.
std::string BatchRequestId(const std::string& label, const std::vector<client::PointCloudFrame>& frames,
                           const client::CompletionOptions& options);

// Runs the batch; returns the exit status: kExitOk when every clip's job
// succeeded (without `wait`: was submitted), kExitJobFailed when a clip
// failed (to load, to be accepted, its job, or writing its result),
// kExitJobCancelled when none failed but a job was cancelled,
// kExitUnavailable when jobs were still running at wait_timeout_s or the
// server could not be reached (run the same command again to resume), and
// the usual codes for a bad DIR or flags.
int RunBatchComplete(const client::MotionPriorClient& client, const BatchCompleteOptions& options);

}  // namespace motionprior::cli

#endif  // MOTIONPRIOR_CLIENT_CLI_BATCH_COMPLETE_H_
