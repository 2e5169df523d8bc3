// motionprior: the command-line client of motionprior-server (no libtorch).
//
//   motionprior info                                   # model version, m, D, joints, limits
//   motionprior health                                 # SERVING / NOT_SERVING
//   motionprior encode walk.npz -o walk_latents.npz    # motion (.npz/.json/.csv) -> latents
//   motionprior encode 02_07.bvh.gz --rig cmu_iclone_cc -o l.npz   # via motionprior-encode-file
//   motionprior decode walk_latents.npz --fps 30 -o walk.bvh
//   motionprior decode walk_latents.npz --timestamps 0,0.1,0.37 --joints -o poses.csv
//   motionprior sample --count 2 --duration-s 4 --seed 7 -o sample.bvh
//   motionprior complete clouds.npz --fps 30 --wait -o walk.bvh   # submit, progress bar, result
//   motionprior complete scans/ --input-fps 10                    # folder of .ply/.xyz: prints the job id
//   motionprior complete --batch takes/ --wait -o completed/      # one job per clip, resumable
//   motionprior jobs list --state running,queued
//   motionprior jobs get|wait|cancel JOB_ID
//   motionprior jobs result JOB_ID --fps 30 -o walk.bvh --latents walk_latents.npz
//   motionprior jobs info                                         # limits, queue, init encoder
//
// Common flags: --target host:port (default $MOTIONPRIOR_TARGET or
// 127.0.0.1:50051), --timeout-s, --json (print the result as JSON on stdout).
// File formats: client/cli/motion_files.h and (completion input)
// core/io/point_cloud_files.h. BVH / AMC / AMASS input and corpus
// clips are handed to motionprior-encode-file (a tool that links core's
// importers), found beside this program or on PATH.
//
// Exit codes: 0 success (health: SERVING); 1 other error; 2 bad usage or
// invalid input (INVALID_ARGUMENT); 3 file not found; 4 server unreachable or
// too slow (UNAVAILABLE, DEADLINE_EXCEEDED); 5 over a server limit
// (RESOURCE_EXHAUSTED); 6 health: not serving; 7 the job FAILED; 8 the job
// was CANCELLED (complete --wait, jobs wait / result); complete --batch: 7
// when a clip failed, 8 when none failed but one was cancelled, 4 when jobs
// were still running at --wait-timeout-s.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <iostream>
#include <map>
#include <new>
#include <optional>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/cli/batch_complete.h"
#include "client/cli/job_output.h"
#include "client/cli/motion_files.h"
#include "client/cli/tls_flags.h"
#include "client/motionprior_client.h"
#include "core/io/npz.h"
#include "core/io/plain_files.h"
#include "core/io/point_cloud_files.h"
#include "tools/support/program.h"

namespace {

namespace cl = ::motionprior::client;
namespace cli = ::motionprior::cli;
namespace io = ::motionprior::io;
namespace program = ::motionprior::program;

using program::kExitError, program::kExitInvalid, program::kExitJobCancelled, program::kExitJobFailed,
    program::kExitNotServing, program::kExitOk, program::kExitUnavailable;
constexpr char kProgram[] = "motionprior";

int Fail(const absl::Status& s) { return program::Fail(kProgram, s); }

struct Common {
  std::string target;
  cl::ClientTls tls;
  std::string token;
  double timeout_s = 30.0;
  bool json = false;
};

absl::StatusOr<std::unique_ptr<cl::MotionPriorClient>> Connect(const Common& common) {
  cl::ClientOptions options;
  options.target = common.target;
  options.tls = common.tls;
  options.bearer_token = common.token;
  options.timeout_s = common.timeout_s;
  return cl::MotionPriorClient::Connect(options);
}

void PrintJson(const nlohmann::json& j) { std::cout << j.dump(1) << "\n"; }

int RunInfo(const Common& common) {
  auto client = Connect(common);
  if (!client.ok()) return Fail(client.status());
  absl::StatusOr<cl::ModelInfo> info = (*client)->GetModelInfo();
  if (!info.ok()) return Fail(info.status());
  if (common.json) {
    PrintJson(cli::ModelInfoToJson(*info));
    return kExitOk;
  }
  std::printf("model %s (%s)\n  m = %lld primitives, D = %lld, S = %lld betas, trained %lld steps",
              info->model_version.c_str(), info->server_version.c_str(), (long long)info->num_primitives,
              (long long)info->latent_dim, (long long)info->num_betas, (long long)info->training_step);
  if (info->validation_mpjpe_mm > 0) std::printf(", validation MPJPE %.1f mm", info->validation_mpjpe_mm);
  std::printf("\n  body model %s: %lld vertices, %lld joints, %lld betas\n", info->body_model.name.c_str(),
              (long long)info->body_model.num_vertices, (long long)info->body_model.num_joints,
              (long long)info->body_model.num_betas);
  std::printf("  pose joints (%zu):", info->pose_joint_names.size());
  for (const std::string& j : info->pose_joint_names) std::printf(" %s", j.c_str());
  const cl::Limits& l = info->limits;
  std::printf("\n  limits: %lld frames, %lld timestamps, %lld vertices, %lld bytes, %lld samples, %.0f s\n",
              (long long)l.max_frames, (long long)l.max_timestamps, (long long)l.max_vertices,
              (long long)l.max_message_bytes, (long long)l.max_sample_count, l.max_duration_s);
  std::printf("  encode refinement: %lld steps by default, at most %lld steps / %.0f ms\n",
              (long long)info->default_refine_iterations, (long long)l.max_refine_iterations,
              l.max_refine_milliseconds);
  if (info->sequence_prior_version.empty()) {
    std::printf("  sample: N(0, I) per primitive (the server has no learned sequence prior)\n");
  } else {
    std::printf("  sample: learned sequence prior %s (step %lld, validation NLL %.3f nats/dim)\n",
                info->sequence_prior_version.c_str(), (long long)info->sequence_prior_step,
                info->sequence_prior_validation_nll);
  }
  return kExitOk;
}

int RunHealth(const Common& common, const std::string& service) {
  auto client = Connect(common);
  if (!client.ok()) return Fail(client.status());
  absl::StatusOr<cl::HealthStatus> status = (*client)->Health(service);
  if (!status.ok()) return Fail(status.status());
  if (common.json) {
    PrintJson({{"service", service}, {"status", cl::HealthStatusName(*status)}});
  } else {
    std::printf("%s\n", cl::HealthStatusName(*status));
  }
  return *status == cl::HealthStatus::kServing ? kExitOk : kExitNotServing;
}

struct EncodeArgs {
  std::string input, output, rig, corpus, clip;
  double fps = 0;
  int64_t refine = -1;  // -1: the server's default
  double refine_ms = 0;
};

// BVH / AMC / AMASS files and corpus clips need core's importers (libtorch),
// which this light program does not link: they go to motionprior-encode-file,
// looked up beside this program (build tree: ../tools/), then on $PATH.
bool NeedsImporter(const EncodeArgs& a) {
  const std::string ext = io::Extension(a.input);
  if (!a.corpus.empty() || ext == "bvh" || ext == "amc" || ext == "gz") return true;
  if (ext != "npz") return false;
  // Decided by content: an AMASS file holds "poses" (axis-angle), a BodyMotion
  // / pose-sequence file "rotations". An unreadable file stays here, where
  // ReadMotionFile reports what is wrong with it.
  absl::StatusOr<io::NpzArchive> archive = io::ReadNpz(a.input);
  return archive.ok() && archive->Find("rotations") == nullptr && archive->Find("poses") != nullptr;
}

int DelegateToImporter(const Common& common, const EncodeArgs& a) {
  std::error_code error;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", error);
  std::string tool = "motionprior-encode-file";
  for (const std::filesystem::path& candidate : {self.parent_path() / tool, self.parent_path() / ".." / "tools" / tool}) {
    if (!error && std::filesystem::exists(candidate)) tool = candidate.string();
  }
  std::vector<std::string> args = {tool, "--target", common.target, "--timeout-s", std::to_string(common.timeout_s)};
  for (std::string& arg : cl::TlsArguments(common.tls)) args.push_back(std::move(arg));
  if (!common.token.empty()) setenv(cl::kTokenVariable, common.token.c_str(), 1);
  if (!a.input.empty()) args.push_back(a.input);
  if (!a.output.empty()) args.insert(args.end(), {"-o", a.output});
  if (!a.rig.empty()) args.insert(args.end(), {"--rig", a.rig});
  if (a.fps > 0) args.insert(args.end(), {"--fps", std::to_string(a.fps)});
  if (a.refine >= 0) args.insert(args.end(), {"--refine", std::to_string(a.refine)});
  if (a.refine_ms > 0) args.insert(args.end(), {"--refine-ms", std::to_string(a.refine_ms)});
  if (!a.corpus.empty()) args.insert(args.end(), {"--corpus", a.corpus, "--clip", a.clip});
  std::vector<char*> argv;
  for (std::string& s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  execvp(argv[0], argv.data());
  return Fail(absl::NotFoundError(absl::StrCat(a.input, ": importing BVH / AMC / AMASS / corpus clips needs ",
                                               "motionprior-encode-file, which was not found beside this program "
                                               "or on PATH")));
}

int RunEncode(const Common& common, const EncodeArgs& a) {
  if (NeedsImporter(a)) {
    if (a.output.empty()) return Fail(absl::InvalidArgumentError("-o: give the latents file to write"));
    return DelegateToImporter(common, a);
  }
  if (a.input.empty()) return Fail(absl::InvalidArgumentError("give a motion file (or --corpus with --clip)"));
  const std::string& input = a.input;
  const std::string& output = a.output;
  absl::StatusOr<cl::PoseSequence> motion = cli::ReadMotionFile(input);
  if (!motion.ok()) return Fail(motion.status());
  auto client = Connect(common);
  if (!client.ok()) return Fail(client.status());
  std::optional<cl::EncodeReport> report;
  absl::StatusOr<cl::Latents> latents = absl::UnknownError("not encoded");
  if (a.refine >= 0 || a.refine_ms > 0) {
    const cl::EncodeRefinement refinement{a.refine >= 0 ? a.refine : 1000, a.refine_ms};
    absl::StatusOr<cl::EncodeResult> result = (*client)->Encode(*motion, refinement);
    if (!result.ok()) return Fail(result.status());
    latents = std::move(result->latents);
    report = result->report;
  } else {
    latents = (*client)->Encode(*motion);
  }
  if (!latents.ok()) return Fail(latents.status());
  if (report && !common.json) {
    std::printf("refined %lld steps in %.0f ms (%s): reconstruction MPJPE %.1f -> %.1f mm\n",
                (long long)report->refine_iterations, report->refine_milliseconds, report->stop_reason.c_str(),
                report->mpjpe_before_mm, report->mpjpe_after_mm);
  }
  if (!output.empty()) {
    if (absl::Status s = cli::WriteLatentsFile(output, *latents); !s.ok()) return Fail(s);
  }
  if (common.json) {
    PrintJson(cli::LatentsToJson(*latents));
  } else {
    std::printf("encoded %zu frames (%.3f s) into %lld x %lld latents (model %s)%s%s\n", motion->timestamps_s.size(),
                latents->duration_s, (long long)latents->z.shape.at(0), (long long)latents->z.shape.at(1),
                latents->model_version.c_str(), output.empty() ? "" : " -> ", output.c_str());
  }
  return kExitOk;
}

int WriteDecoded(const Common& common, const std::string& output, const cl::DecodedMotion& decoded) {
  if (!output.empty()) {
    if (absl::Status s = cli::WriteDecodedFile(output, decoded); !s.ok()) return Fail(s);
  }
  if (common.json) {
    PrintJson(cli::DecodedToJson(decoded));
  } else {
    std::printf("decoded %zu frames%s%s\n", decoded.motion.timestamps_s.size(), output.empty() ? "" : " -> ",
                output.c_str());
  }
  return kExitOk;
}

struct DecodeArgs {
  std::string latents, output, timestamps, timestamps_file, rotation_format = "6d";
  double fps = 0;
  bool joints = false, vertices = false;
};

int RunDecode(const Common& common, const DecodeArgs& a) {
  absl::StatusOr<cl::RotationFormat> format = cl::ParseRotationFormat(a.rotation_format);
  if (!format.ok()) return Fail(format.status());
  absl::StatusOr<cl::Latents> latents = cli::ReadLatentsFile(a.latents);
  if (!latents.ok()) return Fail(latents.status());
  absl::StatusOr<std::vector<double>> t = cli::TimestampsFromFlags(a.fps, a.timestamps, a.timestamps_file, true);
  if (!t.ok()) return Fail(t.status());
  auto client = Connect(common);
  if (!client.ok()) return Fail(client.status());
  const cl::DecodeOutputs outputs = cli::OutputsFor(a.output, a.joints, a.vertices, *format);
  absl::StatusOr<cl::DecodedMotion> decoded =
      a.fps > 0 ? (*client)->DecodeAtFps(*latents, a.fps, outputs) : (*client)->Decode(*latents, *t, outputs);
  if (!decoded.ok()) return Fail(decoded.status());
  return WriteDecoded(common, a.output, *decoded);
}

// ---- Completion jobs ----

using cli::ResultArgs;

void AddResultFlags(CLI::App* command, ResultArgs* a) {
  command->add_option("-o,--output", a->output, "decoded motion (.bvh, .csv, .npz, .json)");
  command->add_option("--latents", a->latents_output, "also write the latents (.npz or .json)");
  command->add_option("--fps", a->fps, "decode at this rate over the input's time span (default 30 with -o)");
  command->add_option("--timestamps", a->timestamps, "decode at these seconds instead, e.g. 0,0.1,0.37");
  command->add_option("--timestamps-file", a->timestamps_file, "file of seconds (one per line or commas)");
  command->add_option("--rotation-format", a->rotation_format, "6d, axis_angle or matrix");
  command->add_flag("--joints", a->joints, "also the 22 joint positions");
  command->add_flag("--vertices", a->vertices, "also the mesh vertices (.npz / .json)");
}

// A final job that did not succeed: its error, and the exit code for it.
int FailJob(const cl::Job& job) {
  std::fprintf(stderr, "motionprior: job %s %s: %s\n", job.job_id.c_str(), cl::JobStateName(job.state),
               std::string(job.error.message()).c_str());
  return job.state == cl::JobState::kCancelled ? kExitJobCancelled : kExitJobFailed;
}

int WriteJobResult(const Common& common, const cl::MotionPriorClient& client, const cl::Job& job,
                   const ResultArgs& a) {
  if (job.state != cl::JobState::kSucceeded) return FailJob(job);
  absl::StatusOr<cl::JobResult> result = cli::FetchJobResult(client, job.job_id, a);
  if (!result.ok()) return Fail(result.status());
  if (common.json) {
    nlohmann::json out = {{"job", cli::JobToJson(result->job)}, {"latents", cli::LatentsToJson(result->latents)}};
    if (result->decoded) out["decoded"] = cli::DecodedToJson(*result->decoded);
    PrintJson(out);
    return kExitOk;
  }
  const cl::CompletionSummary& s = result->job.summary;
  std::printf("job %s: %s after %lld iterations, Chamfer %.2f -> %.2f mm in %.2f s", job.job_id.c_str(),
              s.termination.c_str(), (long long)s.iterations, s.initial_chamfer_mm, s.final_chamfer_mm, s.run_s);
  if (result->decoded) {
    std::printf("; %zu frames -> %s", result->decoded->motion.timestamps_s.size(), a.output.c_str());
  }
  if (!a.latents_output.empty()) std::printf("; latents -> %s", a.latents_output.c_str());
  std::printf("\n");
  return kExitOk;
}

// Follows a job with WatchJob until it is final, drawing the progress bar.
absl::StatusOr<cl::Job> WatchWithProgress(const cl::MotionPriorClient& client, const std::string& job_id,
                                          double timeout_s) {
  program::ProgressBar bar(stderr);
  absl::StatusOr<cl::Job> job = client.WatchJob(
      job_id,
      [&bar](const cl::Job& update) {
        cli::DrawJobProgress(update, &bar);
        return true;
      },
      0.0, {.timeout_s = timeout_s});
  bar.Done();
  if (absl::IsDeadlineExceeded(job.status())) {
    return absl::DeadlineExceededError(absl::StrCat("job ", job_id, " is still running after ", timeout_s,
                                                    " s (--wait-timeout-s); follow it with `motionprior jobs wait ",
                                                    job_id, "`"));
  }
  return job;
}

struct CompleteArgs {
  std::string input, name;
  double input_fps = 0;
  int64_t iterations = 0, patience = 0;
  double learning_rate = 0, prior_weight = -1, tolerance = -1;
  int64_t starts = 0, chamfer_vertices = -1, finalists = 0, repair_passes = -1;  // -1: the server's
  std::optional<bool> per_frame_start;  // unset: the server's default
  bool wait = false;
  double wait_timeout_s = 3600;
  ResultArgs result;
  // --batch DIR (client/cli/batch_complete.h).
  std::string batch, batch_manifest, output_format = "bvh";
  bool retry_failed = false;
};

cl::CompletionOptions CompletionOptionsFrom(const CompleteArgs& a) {
  cl::CompletionOptions options;
  options.max_iterations = a.iterations;
  options.learning_rate = a.learning_rate;
  if (a.prior_weight >= 0) options.prior_weight = a.prior_weight;
  options.patience = a.patience;
  if (a.tolerance >= 0) options.function_tolerance = a.tolerance;
  options.starts = a.starts;
  if (a.chamfer_vertices >= 0) options.chamfer_vertices = a.chamfer_vertices;
  options.per_frame_start = a.per_frame_start;
  options.finalists = a.finalists;
  if (a.repair_passes >= 0) options.repair_passes = a.repair_passes;
  return options;
}

int RunBatchComplete(const Common& common, const CompleteArgs& a) {
  if (!a.input.empty()) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("give INPUT or --batch DIR, not both (", a.input, " and --batch ", a.batch, ")")));
  }
  if (!a.name.empty()) {
    return Fail(absl::InvalidArgumentError("--name: with --batch each job is named after its clip"));
  }
  if (!a.wait && (!a.result.output.empty() || !a.result.latents_output.empty())) {
    return Fail(absl::InvalidArgumentError("-o / --latents need --wait"));
  }
  cli::BatchCompleteOptions options;
  options.dir = a.batch;
  options.manifest = a.batch_manifest;
  options.input_fps = a.input_fps;
  options.completion = CompletionOptionsFrom(a);
  options.wait = a.wait;
  options.wait_timeout_s = a.wait_timeout_s;
  options.result = a.result;
  options.output_format = a.output_format;
  options.retry_failed = a.retry_failed;
  options.json = common.json;
  auto client = Connect(common);
  if (!client.ok()) return Fail(client.status());
  return cli::RunBatchComplete(**client, options);
}

int RunComplete(const Common& common, CompleteArgs a) {
  if (!a.batch.empty()) return RunBatchComplete(common, a);
  if (a.input.empty()) return Fail(absl::InvalidArgumentError("give the point clouds INPUT (or --batch DIR)"));
  absl::StatusOr<std::vector<cl::PointCloudFrame>> frames = io::ReadPointClouds(a.input, {.input_fps = a.input_fps});
  if (!frames.ok()) return Fail(frames.status());
  if (!a.wait && (!a.result.output.empty() || !a.result.latents_output.empty())) {
    return Fail(absl::InvalidArgumentError(
        "-o / --latents need --wait (or fetch the result later: motionprior jobs result JOB_ID -o FILE)"));
  }
  if (a.wait && a.result.output.empty() && a.result.latents_output.empty()) {
    // The result goes somewhere by default: INPUT's name + ".completed.bvh".
    std::filesystem::path input(a.input);
    if (input.filename().empty()) input = input.parent_path();
    a.result.output = input.stem().string() + ".completed.bvh";
  }
  auto client = Connect(common);
  if (!client.ok()) return Fail(client.status());
  cl::CompleteRequest request;
  request.frames = std::move(*frames);
  request.name = a.name.empty() ? std::filesystem::path(a.input).filename().string() : a.name;
  request.options = CompletionOptionsFrom(a);
  absl::StatusOr<cl::Job> job = (*client)->Complete(request);
  if (!job.ok()) return Fail(job.status());
  if (!a.wait) {
    if (common.json) {
      PrintJson(cli::JobToJson(*job));
    } else {
      std::printf("%s\n", job->job_id.c_str());
    }
    return kExitOk;
  }
  std::fprintf(stderr, "job %s: %lld frames, %lld points\n", job->job_id.c_str(), (long long)job->num_frames,
               (long long)job->num_points);
  absl::StatusOr<cl::Job> final_job = WatchWithProgress(**client, job->job_id, a.wait_timeout_s);
  if (!final_job.ok()) return Fail(final_job.status());
  return WriteJobResult(common, **client, *final_job, a.result);
}

struct JobsArgs {
  std::string job_id, states, page_token;
  int page_size = 0;
  bool all = false, wait = false, progress = false;
  double wait_timeout_s = 3600;
  ResultArgs result;
};

int RunJobsList(const Common& common, const cl::MotionPriorClient& client, const JobsArgs& a) {
  cl::ListJobsRequest request;
  for (absl::string_view name : absl::StrSplit(a.states, ',', absl::SkipEmpty())) {
    absl::StatusOr<cl::JobState> state = cl::ParseJobState(std::string(name));
    if (!state.ok()) return Fail(state.status());
    request.states.push_back(*state);
  }
  request.page_size = a.page_size;
  request.page_token = a.page_token;
  nlohmann::json json = nlohmann::json::array();
  while (true) {
    absl::StatusOr<cl::JobList> page = client.ListJobs(request);
    if (!page.ok()) return Fail(page.status());
    for (const cl::Job& job : page->jobs) {
      if (common.json) {
        json.push_back(cli::JobToJson(job));
      } else {
        std::printf("%s\n", cli::JobLine(job).c_str());
      }
    }
    if (page->next_page_token.empty()) break;
    if (!a.all) {
      if (!common.json) std::printf("(more: --page-token %s, or --all)\n", page->next_page_token.c_str());
      break;
    }
    request.page_token = page->next_page_token;
  }
  if (common.json) PrintJson(json);
  return kExitOk;
}

int PrintJob(const Common& common, const cl::Job& job) {
  if (common.json) {
    PrintJson(cli::JobToJson(job));
  } else {
    std::printf("%s", cli::JobDetails(job).c_str());
  }
  return kExitOk;
}

int RunJobs(const Common& common, CLI::App* jobs, const JobsArgs& a) {
  auto client = Connect(common);
  if (!client.ok()) return Fail(client.status());
  const cl::MotionPriorClient& c = **client;
  const std::string command = jobs->get_subcommands().front()->get_name();
  if (command == "list") return RunJobsList(common, c, a);
  if (command == "info") {
    absl::StatusOr<cl::CompletionInfo> info = c.GetCompletionInfo();
    if (!info.ok()) return Fail(info.status());
    if (common.json) {
      PrintJson(cli::CompletionInfoToJson(*info));
      return kExitOk;
    }
    const cl::CompletionLimits& l = info->limits;
    std::printf("completion: %d workers x %d torch threads, queue %d (%d queued, %d running), default %lld iterations"
                "%s, up to %lld segment repair%s\n  init encoder: %s\n  limits: %lld frames, %lld points per frame, %lld points, %.0f s, %lld iterations\n"
                "  finished jobs kept %.0f s\n",
                info->workers, info->torch_threads, info->queue_capacity, info->queued, info->running,
                (long long)info->default_iterations, info->default_per_frame_start ? " with the per-frame start" : "",
                (long long)info->default_repair_passes, info->default_repair_passes == 1 ? "" : "s",
                info->init_encoder.empty() ? "none (z_init = 0)" : info->init_encoder.c_str(),
                (long long)l.max_frames, (long long)l.max_points_per_frame, (long long)l.max_total_points,
                l.max_duration_s, (long long)l.max_iterations, info->retention_s);
    return kExitOk;
  }
  absl::StatusOr<cl::Job> job;
  if (command == "get") {
    job = c.GetJob(a.job_id);
  } else if (command == "cancel") {
    job = c.CancelJob(a.job_id);
    if (job.ok() && a.wait && !cl::IsFinal(job->state)) job = c.WaitJob(a.job_id, {.timeout_s = a.wait_timeout_s});
  } else if (command == "wait") {
    job = a.progress ? WatchWithProgress(c, a.job_id, a.wait_timeout_s) : c.WaitJob(a.job_id, {.timeout_s = a.wait_timeout_s});
  } else if (command == "result") {
    job = c.GetJob(a.job_id);
    if (!job.ok()) return Fail(job.status());
    return WriteJobResult(common, c, *job, a.result);
  }
  if (!job.ok()) return Fail(job.status());
  PrintJob(common, *job);
  if (command == "wait" && job->state != cl::JobState::kSucceeded) return FailJob(*job);
  return kExitOk;
}

struct SampleArgs {
  int count = 1;
  double duration_s = 4.0, fps = 30.0;
  uint64_t seed = 0;
  double temperature = 1.0;
  std::string output;
  std::string prior = "default";
  std::vector<float> betas;
  // A latents file whose first `given_primitives` primitives are kept.
  std::string given;
  int given_primitives = 0;
  // `continue`: the motion file to continue, and the fit's steps (-1: the server's).
  std::string continue_from;
  int fit_iterations = -1;
  // `sample --no-ground`: leave the draws where they decode (origin y 0).
  bool no_ground = false;
};

// "out.bvh" -> "out_1.bvh" for the second of several samples.
std::string NumberedPath(const std::string& path, int index, int count) {
  if (count == 1) return path;
  const size_t dot = path.rfind('.');
  return dot == std::string::npos ? absl::StrCat(path, "_", index)
                                  : absl::StrCat(path.substr(0, dot), "_", index, path.substr(dot));
}

int RunSample(const Common& common, const SampleArgs& a) {
  const std::string ext = io::Extension(a.output);
  const bool latents_only = ext == "npz" && a.fps <= 0;
  cl::SampleRequest request;
  request.count = a.count;
  request.duration_s = a.duration_s;
  request.seed = a.seed;
  request.temperature = a.temperature;
  absl::StatusOr<cl::SamplePrior> prior = cl::ParseSamplePrior(a.prior);
  if (!prior.ok()) return Fail(prior.status());
  request.prior = *prior;
  request.betas = a.betas;
  request.ground = !a.no_ground;
  if (!a.given.empty()) {
    absl::StatusOr<cl::Latents> given = cli::ReadLatentsFile(a.given);
    if (!given.ok()) return Fail(given.status());
    const int64_t m = given->z.shape.empty() ? 0 : given->z.shape[0];
    if (a.given_primitives < 1 || a.given_primitives >= m) {
      return Fail(absl::InvalidArgumentError(
          absl::StrCat("--given-primitives: must be in [1, ", m - 1, "] for ", a.given, " (", m, " primitives)")));
    }
    const int64_t d = given->z.shape[1];
    cl::FloatArray z;
    z.shape = {a.given_primitives, d};
    z.values.assign(given->z.values.begin(), given->z.values.begin() + a.given_primitives * d);
    request.given_z = std::move(z);
    if (request.betas.empty()) request.betas = given->betas;
  }
  if (!a.continue_from.empty()) {
    absl::StatusOr<cl::PoseSequence> motion = cli::ReadMotionFile(a.continue_from);
    if (!motion.ok()) return Fail(motion.status());
    request.continue_from = std::move(*motion);
    if (a.fit_iterations >= 0) request.continue_fit_iterations = a.fit_iterations;
  }
  if (!latents_only) request.decode_fps = a.fps;
  request.decode_outputs.bvh = ext == "bvh";
  auto client = Connect(common);
  if (!client.ok()) return Fail(client.status());
  absl::StatusOr<cl::SampleResult> result = (*client)->Sample(request);
  if (!result.ok()) return Fail(result.status());
  nlohmann::json json = nlohmann::json::array();
  for (int i = 0; i < static_cast<int>(result->latents.size()); ++i) {
    const std::string path = a.output.empty() ? "" : NumberedPath(a.output, i, a.count);
    absl::Status s = absl::OkStatus();
    if (!path.empty()) {
      s = latents_only || i >= static_cast<int>(result->decoded.size())
              ? cli::WriteLatentsFile(path, result->latents[i])
              : cli::WriteDecodedFile(path, result->decoded[i]);
    }
    if (!s.ok()) return Fail(s);
    nlohmann::json item = {{"latents", cli::LatentsToJson(result->latents[i])}};
    if (i < static_cast<int>(result->decoded.size())) item["decoded"] = cli::DecodedToJson(result->decoded[i]);
    json.push_back(item);
    if (!common.json) {
      std::printf("sample %d (seed %llu, %s prior%s%s)%s%s\n", i, (unsigned long long)a.seed,
                  cl::SamplePriorName(result->prior), result->sequence_prior_version.empty() ? "" : " ",
                  result->sequence_prior_version.c_str(), path.empty() ? "" : " -> ", path.c_str());
    }
  }
  if (common.json) PrintJson(json);
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("motionprior: client of the motion-prior gRPC service");
  app.require_subcommand(1);
  Common common;
  const char* env_target = std::getenv("MOTIONPRIOR_TARGET");
  common.target = env_target != nullptr ? env_target : "127.0.0.1:50051";
  app.add_option("--target", common.target, "server host:port (default $MOTIONPRIOR_TARGET or 127.0.0.1:50051)");
  app.add_option("--timeout-s", common.timeout_s, "deadline of each call, seconds (retries included)");
  cl::AddTlsFlags(app, &common.tls);
  cl::AddTokenFlag(app, &common.token);
  app.add_flag("--json", common.json, "print the result as JSON on stdout");

  CLI::App* info = app.add_subcommand("info", "model version, m, D, joints, body model, limits");
  std::string service;
  CLI::App* health = app.add_subcommand("health", "grpc.health.v1 status (exit 0 when SERVING, 6 otherwise)");
  health->add_option("--service", service, "\"\" (the server) or motionprior.v1.MotionPrior");
  EncodeArgs encode_args;
  CLI::App* encode = app.add_subcommand(
      "encode", "motion (.npz, .json, .csv; BVH / AMC / AMASS / corpus clip via motionprior-encode-file) -> latents");
  encode->add_option("input", encode_args.input, "motion file");
  encode->add_option("-o,--output", encode_args.output, "latents file (.npz or .json)");
  encode->add_option("--rig", encode_args.rig, "BVH / AMC: joint map name (e.g. cmu_mb, cmu_daz, hdm05)");
  encode->add_option("--fps", encode_args.fps, "BVH / AMC: true frame rate, overriding the file's");
  encode->add_option("--corpus", encode_args.corpus, "corpus file instead of an input (with --clip)");
  encode->add_option("--clip", encode_args.clip, "with --corpus: the clip's name, e.g. cmu_daz/60_01");
  encode->add_option("--refine", encode_args.refine,
                     "refine the encoder's latents by this many steps through the decoder (default: the server's)");
  encode->add_option("--refine-ms", encode_args.refine_ms, "refinement time budget, milliseconds (0: none)");
  DecodeArgs decode_args;
  CLI::App* decode = app.add_subcommand("decode", "latents + timestamps or --fps -> .bvh, .csv, .npz or .json");
  decode->add_option("latents", decode_args.latents, "latents file (.npz or .json)")->required();
  decode->add_option("-o,--output", decode_args.output, "output (.bvh, .csv, .npz, .json)");
  decode->add_option("--fps", decode_args.fps, "decode at this rate over the whole clip");
  decode->add_option("--timestamps", decode_args.timestamps, "comma-separated seconds, e.g. 0,0.1,0.37");
  decode->add_option("--timestamps-file", decode_args.timestamps_file, "file of seconds (one per line or commas)");
  decode->add_option("--rotation-format", decode_args.rotation_format, "6d, axis_angle or matrix");
  decode->add_flag("--joints", decode_args.joints, "also the 22 joint positions");
  decode->add_flag("--vertices", decode_args.vertices, "also the mesh vertices (.npz / .json)");
  SampleArgs sample_args;
  CLI::App* sample = app.add_subcommand("sample", "draw motions from the prior -> .bvh (or latents .npz / .json)");
  sample->add_option("--count", sample_args.count, "motions");
  sample->add_option("--duration-s", sample_args.duration_s, "seconds per motion");
  sample->add_option("--seed", sample_args.seed, "random seed (same seed, same motions)");
  sample->add_option("--temperature", sample_args.temperature, "scales the prior's standard deviation");
  sample->add_option("--fps", sample_args.fps, "decode rate (0 with .npz output: latents only)");
  sample->add_option("-o,--output", sample_args.output, "output; several samples get _0, _1, ... suffixes");
  sample->add_option("--prior", sample_args.prior,
                     "default (the server's learned prior when it has one), learned, or gaussian (N(0, I))");
  sample->add_option("--betas", sample_args.betas, "body shape, comma-separated (default: the mean body)")
      ->delimiter(',');
  sample->add_option("--given", sample_args.given, "latents file whose first --given-primitives are kept");
  sample->add_option("--given-primitives", sample_args.given_primitives, "k: primitives of --given to keep");
  sample->add_flag("--no-ground", sample_args.no_ground,
                   "leave each draw where it decodes (by default it stands on the training motions' floor)");
  SampleArgs continue_args;
  CLI::App* continue_motion = app.add_subcommand(
      "continue", "a motion file -> the same motion going on for --duration-s more (learned prior), .bvh / .npz");
  continue_motion->add_option("input", continue_args.continue_from, "motion file (.npz, .json, .csv)")->required();
  continue_motion->add_option("--duration-s", continue_args.duration_s, "seconds after the given motion");
  continue_motion->add_option("--count", continue_args.count, "continuations");
  continue_motion->add_option("--seed", continue_args.seed, "random seed (same seed, same continuations)");
  continue_motion->add_option("--temperature", continue_args.temperature, "scales the prior's standard deviations");
  continue_motion->add_option("--fps", continue_args.fps, "decode rate (0 with .npz output: latents only)");
  continue_motion->add_option("--fit-iterations", continue_args.fit_iterations,
                              "steps fitting the given motion's primitives (default: the server's, 100)");
  continue_motion->add_option("-o,--output", continue_args.output, "output; several get _0, _1, ... suffixes");
  continue_args.duration_s = 2.0;

  CompleteArgs complete_args;
  CLI::App* complete = app.add_subcommand(
      "complete", "point clouds (.npz, or a folder of .ply / .xyz) -> a completion job; --wait: progress and result");
  complete->add_option("input", complete_args.input, "point clouds: .npz or a folder of .ply / .xyz files");
  complete->add_option("--batch", complete_args.batch,
                       "instead of INPUT: a folder of clips (each *.npz, each subfolder of .ply / .xyz frames), one "
                       "job each, named after the clip; rerunning it follows the same jobs (docs/completion.md). "
                       "With --wait: -o and --latents are folders (default: DIR), results LABEL.completed.bvh; "
                       "exit 0 when every job succeeded, 7 when a clip failed, 8 when one was cancelled, 4 when "
                       "jobs were still running at --wait-timeout-s");
  complete->add_option("--batch-manifest", complete_args.batch_manifest,
                       "with --batch: the manifest of label -> job id, state, output (default "
                       "DIR/.motionprior-batch.json)");
  complete->add_option("--output-format", complete_args.output_format,
                       "with --batch --wait: bvh (default), csv, npz or json");
  complete->add_flag("--retry-failed", complete_args.retry_failed,
                     "with --batch: a clip whose job failed or was cancelled gets a new job");
  complete->add_option("--input-fps", complete_args.input_fps,
                       "frame rate of an input without timestamps (timestamps.txt / \"timestamps\")");
  complete->add_option("--name", complete_args.name, "job name (default: the input's file name)");
  complete->add_option("--iterations", complete_args.iterations, "optimizer iterations (0: the server's default)");
  complete->add_option("--learning-rate", complete_args.learning_rate, "Adam learning rate (0: default)");
  complete->add_option("--prior-weight", complete_args.prior_weight, "lambda_prior (default: the server's)");
  complete->add_option("--tolerance", complete_args.tolerance,
                       "a plateau: the lowest loss gained less than this fraction in --patience iterations "
                       "(two plateaus lower the learning rate, the third stops)");
  complete->add_option("--patience", complete_args.patience, "iterations a plateau lasts (0: default)");
  complete->add_option("--starts", complete_args.starts,
                       "initial facings given a short fit before the main one, 1..8 (0: default)");
  complete->add_option("--finalists", complete_args.finalists,
                       "of those, how many get a full fit each, the closest to the clouds kept, 1..8 (0: default, 1; "
                       "4: lower error in 5 of 6 measured cells for about 2.5x the time, docs/completion.md)");
  complete->add_option("--repair-passes", complete_args.repair_passes,
                       "segment repairs, 0..3: the second the fit is worst at is completed on its own and the whole "
                       "fitted again from it, the better kept (docs/completion.md; default: the server's)");
  complete->add_option("--chamfer-vertices", complete_args.chamfer_vertices,
                       "mesh vertices the Chamfer sees, an even subset (0: all; default: the server's)");
  program::AddOnOffFlag(
      *complete, "per-frame-start", [&complete_args](bool on) { complete_args.per_frame_start = on; },
      "a rough per-frame fit of every cloud gets a full fit of its own beside the best facing's (lower error in "
      "every measured cell, about 2x the time: docs/completion.md; default: the server's, on)",
      "the facings' start alone (faster)");
  complete->add_flag("--wait", complete_args.wait, "follow the job (progress bar on stderr) and write its result");
  complete->add_option("--wait-timeout-s", complete_args.wait_timeout_s, "how long --wait follows the job, seconds");
  AddResultFlags(complete, &complete_args.result);

  JobsArgs jobs_args;
  CLI::App* jobs = app.add_subcommand("jobs", "completion jobs: list, get, wait, cancel, result, info");
  jobs->require_subcommand(1);
  CLI::App* jobs_list = jobs->add_subcommand("list", "jobs, newest first");
  jobs_list->add_option("--state", jobs_args.states, "only these states, e.g. running,queued");
  jobs_list->add_option("--page-size", jobs_args.page_size, "jobs per page (0: 50)");
  jobs_list->add_option("--page-token", jobs_args.page_token, "continue after an earlier page");
  jobs_list->add_flag("--all", jobs_args.all, "follow every page");
  for (const char* name : {"get", "wait", "cancel", "result"}) {
    static const std::map<std::string, std::string> help = {
        {"get", "a job's state, progress and summary"},
        {"wait", "until the job ends (exit 0 SUCCEEDED, 7 FAILED, 8 CANCELLED, 4 still running at the timeout)"},
        {"cancel", "cancel a queued or running job"},
        {"result", "a succeeded job's motion (-o) and/or latents (--latents)"}};
    CLI::App* sub = jobs->add_subcommand(name, help.at(name));
    sub->add_option("job_id", jobs_args.job_id, "the job's id (job-...)")->required();
    if (std::string(name) == "wait" || std::string(name) == "cancel") {
      sub->add_option("--wait-timeout-s", jobs_args.wait_timeout_s, "seconds to wait");
    }
    if (std::string(name) == "wait") sub->add_flag("--progress", jobs_args.progress, "draw a progress bar (WatchJob)");
    if (std::string(name) == "cancel") sub->add_flag("--wait", jobs_args.wait, "until the job has ended");
    if (std::string(name) == "result") AddResultFlags(sub, &jobs_args.result);
  }
  jobs->add_subcommand("info", "completion limits, queue, workers, init encoder");

  if (std::optional<int> exit = program::ParseCommandLine(app, argc, argv)) return *exit;
  // The readers return statuses for what they know to check; anything that
  // still throws (an allocation a file's claims provoke, a library's own
  // exception) ends as a message and an exit status, never as an abort.
  try {
    if (*info) return RunInfo(common);
    if (*health) return RunHealth(common, service);
    if (*encode) return RunEncode(common, encode_args);
    if (*decode) return RunDecode(common, decode_args);
    if (*sample) return RunSample(common, sample_args);
    if (*continue_motion) return RunSample(common, continue_args);
    if (*complete) return RunComplete(common, complete_args);
    if (*jobs) return RunJobs(common, jobs, jobs_args);
  } catch (const std::bad_alloc&) {
    std::cerr << "error: out of memory (an input claims more data than this machine holds)\n";
    return kExitError;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitError;
  }
  return kExitInvalid;
}
