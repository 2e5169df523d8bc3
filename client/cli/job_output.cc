#include "client/cli/job_output.h"

#include <ctime>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/cli/motion_files.h"
#include "core/io/plain_files.h"

namespace motionprior::cli {
namespace {

using client::Job;
using client::JobState;

// "2026-12-13 04:25:34" (local time) or "-" for 0.
std::string TimeOfDay(double seconds_since_epoch) {
  if (seconds_since_epoch <= 0) return "-";
  const std::time_t t = static_cast<std::time_t>(seconds_since_epoch);
  std::tm local{};
  localtime_r(&t, &local);
  char text[32];
  std::strftime(text, sizeof(text), "%Y-%m-%d %H:%M:%S", &local);
  return text;
}

}  // namespace

nlohmann::json JobToJson(const Job& job) {
  const client::JobProgress& p = job.progress;
  const client::CompletionSummary& s = job.summary;
  nlohmann::json out = {
      {"job_id", job.job_id},
      {"state", client::JobStateName(job.state)},
      {"name", job.name},
      {"request_id", job.request_id},
      {"owner", job.owner},
      {"create_time_s", job.create_time_s},
      {"start_time_s", job.start_time_s},
      {"end_time_s", job.end_time_s},
      {"expire_time_s", job.expire_time_s},
      {"num_frames", job.num_frames},
      {"num_points", job.num_points},
      {"duration_s", job.duration_s},
      {"queue_wait_s", job.queue_wait_s},
      {"attempts", job.attempts},
      {"cancel_requested", job.cancel_requested},
      {"progress",
       {{"fraction", p.fraction}, {"stage", p.stage}, {"iteration", p.iteration},
        {"max_iterations", p.max_iterations}, {"loss", p.loss}, {"chamfer_mm", p.chamfer_mm},
        {"elapsed_s", p.elapsed_s}, {"eta_s", p.eta_s}}},
  };
  if (job.state == JobState::kSucceeded) {
    out["summary"] = {{"termination", s.termination},
                      {"iterations", s.iterations},
                      {"initial_chamfer_mm", s.initial_chamfer_mm},
                      {"final_chamfer_mm", s.final_chamfer_mm},
                      {"init_s", s.init_s},
                      {"run_s", s.run_s},
                      {"used_init_encoder", s.used_init_encoder},
                      {"best_iteration", s.best_iteration},
                      {"starts_tried", s.starts_tried},
                      {"repairs_tried", s.repairs_tried},
                      {"repairs_kept", s.repairs_kept}};
  }
  if (!job.error.ok()) {
    out["error"] = {{"code", absl::StatusCodeToString(job.error.code())}, {"message", std::string(job.error.message())}};
  }
  if (job.latents) out["latents"] = LatentsToJson(*job.latents);
  return out;
}

nlohmann::json CompletionInfoToJson(const client::CompletionInfo& info) {
  const client::CompletionLimits& l = info.limits;
  return {{"limits",
           {{"max_frames", l.max_frames},
            {"max_points_per_frame", l.max_points_per_frame},
            {"max_total_points", l.max_total_points},
            {"max_duration_s", l.max_duration_s},
            {"max_iterations", l.max_iterations}}},
          {"queue_capacity", info.queue_capacity},
          {"workers", info.workers},
          {"torch_threads", info.torch_threads},
          {"queued", info.queued},
          {"running", info.running},
          {"init_encoder", info.init_encoder},
          {"retention_s", info.retention_s},
          {"default_iterations", info.default_iterations},
          {"default_per_frame_start", info.default_per_frame_start},
          {"default_repair_passes", info.default_repair_passes}};
}

std::string JobLine(const Job& job) {
  std::string line = absl::StrFormat("%-22s %-9s %4d frames %8d points", job.job_id, client::JobStateName(job.state),
                                     job.num_frames, job.num_points);
  if (job.state == JobState::kSucceeded) {
    absl::StrAppendFormat(&line, "  %4d it  %7.1f mm", job.summary.iterations, job.summary.final_chamfer_mm);
  } else if (job.state == JobState::kRunning) {
    absl::StrAppendFormat(&line, "  %4d/%d it  %5.1f mm", job.progress.iteration, job.progress.max_iterations,
                          job.progress.chamfer_mm);
  }
  if (!job.name.empty()) absl::StrAppend(&line, "  ", job.name);
  if (!job.error.ok()) absl::StrAppend(&line, "  (", job.error.message(), ")");
  return line;
}

std::string JobDetails(const Job& job) {
  std::string text = absl::StrFormat("job %s: %s%s\n", job.job_id, client::JobStateName(job.state),
                                     job.cancel_requested ? " (cancel requested)" : "");
  if (!job.name.empty()) absl::StrAppend(&text, "  name        ", job.name, "\n");
  absl::StrAppendFormat(&text, "  input       %d frames, %d points, %.3f s\n", job.num_frames, job.num_points,
                        job.duration_s);
  absl::StrAppend(&text, "  created     ", TimeOfDay(job.create_time_s), "\n");
  if (job.start_time_s > 0) {
    absl::StrAppendFormat(&text, "  started     %s (queued %.2f s, run %d)\n", TimeOfDay(job.start_time_s),
                          job.queue_wait_s, job.attempts);
  }
  if (job.end_time_s > 0) {
    absl::StrAppend(&text, "  ended       ", TimeOfDay(job.end_time_s), " (kept until ", TimeOfDay(job.expire_time_s),
                    ")\n");
  }
  const client::JobProgress& p = job.progress;
  if (job.state == JobState::kRunning || job.state == JobState::kQueued) {
    absl::StrAppendFormat(&text, "  progress    %s, iteration %d of %d, loss %.5f, Chamfer %.2f mm, ETA %.1f s\n",
                          p.stage, p.iteration, p.max_iterations, p.loss, p.chamfer_mm, p.eta_s);
  }
  if (job.state == JobState::kSucceeded) {
    const client::CompletionSummary& s = job.summary;
    absl::StrAppendFormat(&text, "  result      %s after %d iterations, Chamfer %.2f -> %.2f mm, %.2f s%s\n",
                          s.termination, s.iterations, s.initial_chamfer_mm, s.final_chamfer_mm, s.run_s,
                          s.used_init_encoder ? "" : " (no init encoder: z_init = 0)");
  }
  if (!job.error.ok()) {
    absl::StrAppend(&text, "  error       ", absl::StatusCodeToString(job.error.code()), ": ", job.error.message(),
                    "\n");
  }
  return text;
}

void DrawJobProgress(const Job& job, program::ProgressBar* bar) {
  const client::JobProgress& p = job.progress;
  const double fraction = job.state == JobState::kSucceeded ? 1.0 : p.fraction;
  std::string detail;
  if (job.state == JobState::kRunning && p.iteration > 0) {
    detail = absl::StrFormat("it %d/%d  loss %.5f  Chamfer %.1f mm  ETA %.0f s", p.iteration, p.max_iterations, p.loss,
                             p.chamfer_mm, p.eta_s);
  } else {
    detail = p.stage;
  }
  bar->Update(fraction, client::JobStateName(job.state), detail);
}

absl::StatusOr<std::vector<double>> TimestampsFromFlags(double fps, const std::string& timestamps,
                                                        const std::string& timestamps_file, bool required) {
  const int sources = (fps > 0) + !timestamps.empty() + !timestamps_file.empty();
  if (sources > 1 || (required && sources == 0)) {
    return absl::InvalidArgumentError("give exactly one of --fps, --timestamps, --timestamps-file");
  }
  if (timestamps.empty() && timestamps_file.empty()) return std::vector<double>();
  absl::StatusOr<std::string> text =
      timestamps_file.empty() ? absl::StatusOr<std::string>(timestamps) : io::ReadTextFile(timestamps_file);
  if (!text.ok()) return text.status();
  return ParseTimestamps(*text, timestamps_file.empty() ? "--timestamps" : timestamps_file);
}

client::DecodeOutputs OutputsFor(const std::string& output, bool joints, bool vertices,
                                 client::RotationFormat format) {
  client::DecodeOutputs o;
  o.rotation_format = format;
  o.joints = joints;
  o.vertices = vertices;
  o.bvh = io::Extension(output) == "bvh";
  return o;
}

absl::StatusOr<client::JobResult> FetchJobResult(const client::MotionPriorClient& client, const std::string& job_id,
                                                 const ResultArgs& a) {
  absl::StatusOr<client::RotationFormat> format = client::ParseRotationFormat(a.rotation_format);
  if (!format.ok()) return format.status();
  absl::StatusOr<std::vector<double>> t = TimestampsFromFlags(a.fps, a.timestamps, a.timestamps_file, false);
  if (!t.ok()) return t.status();
  client::JobResultRequest request;
  if (!a.output.empty()) {
    request.timestamps_s = *t;
    request.fps = t->empty() && a.fps <= 0 ? 30.0 : a.fps;
    request.outputs = OutputsFor(a.output, a.joints, a.vertices, *format);
  }
  absl::StatusOr<client::JobResult> result = client.GetJobResult(job_id, request);
  if (!result.ok()) return result.status();
  if (!a.latents_output.empty()) {
    if (absl::Status s = WriteLatentsFile(a.latents_output, result->latents); !s.ok()) return s;
  }
  if (result->decoded) {
    if (absl::Status s = WriteDecodedFile(a.output, *result->decoded); !s.ok()) return s;
  }
  return result;
}

}  // namespace motionprior::cli
