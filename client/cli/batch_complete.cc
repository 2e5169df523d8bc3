#include "client/cli/batch_complete.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/io/plain_files.h"
#include "core/io/point_cloud_files.h"
#include "core/util/status_macros.h"
#include "tools/support/program.h"

namespace motionprior::cli {
namespace {

namespace fs = std::filesystem;
using client::Job;
using client::JobState;
using Clock = std::chrono::steady_clock;

constexpr char kProgram[] = "motionprior";
constexpr char kManifestName[] = ".motionprior-batch.json";

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// FNV-1a, 64 bits: stable across runs, builds and machines (absl::Hash is not).
class Fnv1a {
 public:
  void Add(const void* data, size_t size) {
    const auto* bytes = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < size; ++i) hash_ = (hash_ ^ bytes[i]) * 0x100000001b3ULL;
  }
  void Add(const std::string& text) {
    const uint64_t size = text.size();
    Add(&size, sizeof(size));
    Add(text.data(), text.size());
  }
  uint64_t hash() const { return hash_; }

 private:
  uint64_t hash_ = 0xcbf29ce484222325ULL;
};

std::string OptionsText(const client::CompletionOptions& o) {
  auto opt = [](const auto& value) { return value ? absl::StrCat(*value) : std::string("-"); };
  return absl::StrCat("it=", o.max_iterations, " lr=", o.learning_rate, " prior=", opt(o.prior_weight),
                      " tol=", opt(o.function_tolerance), " patience=", o.patience,
                      " betas=", o.optimize_betas ? (*o.optimize_betas ? "1" : "0") : "-", " starts=", o.starts,
                      " chamfer=", opt(o.chamfer_vertices),
                      " pfs=", o.per_frame_start ? (*o.per_frame_start ? "1" : "0") : "-",
                      o.finalists > 0 ? absl::StrCat(" finalists=", o.finalists) : std::string());
}

bool IsFrameFile(const fs::path& p) {
  const std::string ext = io::Extension(p.string());
  return ext == "ply" || ext == "xyz";
}

// Outputs a batch writes next to its clips (and must not read back as clips).
bool IsBatchOutput(const std::string& name) {
  const std::string lower = absl::AsciiStrToLower(name);
  return absl::StrContains(lower, ".completed.") || absl::EndsWith(lower, ".latents.npz");
}

// Redrawn in place on a terminal; elsewhere (a log, a pipe) printed as a line
// when it changes, the transient part (a countdown) left out.
class StatusLine {
 public:
  explicit StatusLine(std::FILE* out) : out_(out), terminal_(isatty(fileno(out)) != 0) {}
  ~StatusLine() { Done(); }

  void Show(const std::string& text, const std::string& transient = "") {
    if (terminal_) {
      std::fprintf(out_, "\r\033[K%s%s%s", text.c_str(), transient.empty() ? "" : "  ", transient.c_str());
      drawn_ = true;
    } else if (text != last_) {
      std::fprintf(out_, "%s\n", text.c_str());
    }
    last_ = text;
    std::fflush(out_);
  }
  // A line of its own, above the status line.
  void Print(const std::string& line) {
    if (terminal_ && drawn_) std::fprintf(out_, "\r\033[K");
    std::fprintf(out_, "%s\n", line.c_str());
    drawn_ = false;
    std::fflush(out_);
  }
  void Done() {
    if (terminal_ && drawn_) std::fprintf(out_, "\n");
    drawn_ = false;
  }

 private:
  std::FILE* out_;
  bool terminal_;
  bool drawn_ = false;
  std::string last_;
};

// One clip's run: what is known of its job, and how it ended for us.
struct ClipRun {
  BatchClip clip;
  std::string request_id;
  int retry = 0;                // --retry-failed resubmissions so far (manifest)
  std::optional<Job> job;       // the latest state seen (latents dropped)
  std::string error;            // this side's failure: load, submission, result
  std::string output, latents;  // result paths of this run ("" latents: none)
  bool result_written = false;
  bool written_before = false;  // by an earlier run (the manifest says so, the files are there)
  bool reported = false;        // its end has been shown

  bool Submitted() const { return job.has_value(); }
  bool Final() const { return !error.empty() || (job && client::IsFinal(job->state)); }
  bool Failed() const { return !error.empty() || (job && job->state == JobState::kFailed); }
  bool Cancelled() const { return error.empty() && job && job->state == JobState::kCancelled; }
  bool Succeeded() const { return error.empty() && job && job->state == JobState::kSucceeded; }
  std::string Reason() const {
    if (!error.empty()) return error;
    if (job && !job->error.ok()) {
      return absl::StrCat(absl::StatusCodeToString(job->error.code()), ": ", job->error.message());
    }
    return "";
  }
};

std::string StatusText(const absl::Status& s) {
  return absl::StrCat(absl::StatusCodeToString(s.code()), ": ", s.message());
}

bool IsQueueFull(const absl::Status& s) {
  return absl::IsResourceExhausted(s) && absl::StrContains(absl::AsciiStrToLower(s.message()), "queue");
}

bool IsTransport(const absl::Status& s) { return absl::IsUnavailable(s) || absl::IsDeadlineExceeded(s); }

// A manifest entry's fields, whatever a hand-edited file holds.
std::string Str(const nlohmann::json& entry, const char* key) {
  if (!entry.is_object() || !entry.contains(key) || !entry[key].is_string()) return "";
  return entry[key].get<std::string>();
}
bool Bool(const nlohmann::json& entry, const char* key) {
  return entry.is_object() && entry.contains(key) && entry[key].is_boolean() && entry[key].get<bool>();
}
int Int(const nlohmann::json& entry, const char* key) {
  if (!entry.is_object() || !entry.contains(key) || !entry[key].is_number_integer()) return 0;
  return entry[key].get<int>();
}

class Batch {
 public:
  Batch(const client::MotionPriorClient& client, const BatchCompleteOptions& options)
      : client_(client), o_(options), status_(stderr) {}

  int Run();

 private:
  absl::Status Prepare();
  void ReadManifest();
  void WriteManifest();
  nlohmann::json ManifestJson() const;
  // Loads and submits (or finds again) run `i`: OK when it is settled (a job,
  // or a failure of its own); RESOURCE_EXHAUSTED when the queue is full;
  // UNAVAILABLE / DEADLINE_EXCEEDED when the server cannot be reached.
  absl::Status Submit(ClipRun& run);
  // A job that is already ours (a manifest's job id): NOT_FOUND when the
  // server no longer has it.
  absl::StatusOr<Job> FindKnownJob(const ClipRun& run);
  // Polls the unfinished jobs; *left_queue: how many left QUEUED.
  absl::Status Poll(int* left_queue);
  // The manifest's entry for the run (null when it has none).
  const nlohmann::json& Entry(const ClipRun& run) const {
    static const nlohmann::json kNone;
    return manifest_.contains(run.clip.label) ? manifest_.at(run.clip.label) : kNone;
  }
  void Finish(ClipRun& run);
  void DrawStatus(const std::string& transient);
  int Summarize(bool timed_out);
  void SetJob(ClipRun& run, Job job) {
    job.latents.reset();
    dirty_ |= !run.job || run.job->job_id != job.job_id || run.job->state != job.state;  // the manifest's fields
    run.job = std::move(job);
  }

  const client::MotionPriorClient& client_;
  const BatchCompleteOptions& o_;
  std::string manifest_path_, out_dir_, latents_dir_;
  std::vector<ClipRun> runs_;
  nlohmann::json manifest_ = nlohmann::json::object();  // as read: label -> entry
  bool dirty_ = false;
  bool manifest_warned_ = false;
  StatusLine status_;
};

absl::Status Batch::Prepare() {
  const std::string ext = absl::AsciiStrToLower(o_.output_format);
  if (ext != "bvh" && ext != "csv" && ext != "npz" && ext != "json") {
    return absl::InvalidArgumentError(
        absl::StrCat("--output-format: ", o_.output_format, " (give bvh, csv, npz or json)"));
  }
  MP_ASSIGN_OR_RETURN(std::vector<BatchClip> clips, FindBatchClips(o_.dir));
  manifest_path_ = o_.manifest.empty() ? (fs::path(o_.dir) / kManifestName).string() : o_.manifest;
  out_dir_ = o_.result.output.empty() ? o_.dir : o_.result.output;
  latents_dir_ = o_.result.latents_output;
  if (o_.wait) {
    for (const std::string& d : {out_dir_, latents_dir_}) {
      if (d.empty()) continue;
      std::error_code error;
      if (fs::exists(d) && !fs::is_directory(d)) {
        return absl::InvalidArgumentError(absl::StrCat(d, ": with --batch, -o and --latents name folders"));
      }
      fs::create_directories(d, error);
      if (error) return absl::PermissionDeniedError(absl::StrCat(d, ": cannot create the folder: ", error.message()));
    }
  }
  for (BatchClip& clip : clips) {
    ClipRun run;
    run.output = (fs::path(out_dir_) / (clip.label + ".completed." + ext)).string();
    if (!latents_dir_.empty()) run.latents = (fs::path(latents_dir_) / (clip.label + ".latents.npz")).string();
    run.clip = std::move(clip);
    runs_.push_back(std::move(run));
  }
  ReadManifest();
  return absl::OkStatus();
}

void Batch::ReadManifest() {
  if (!fs::exists(manifest_path_)) return;
  absl::StatusOr<std::string> text = io::ReadTextFile(manifest_path_);
  nlohmann::json j = text.ok() ? nlohmann::json::parse(*text, nullptr, /*allow_exceptions=*/false)
                               : nlohmann::json();
  if (!j.is_object() || !j.contains("clips") || !j["clips"].is_object()) {
    status_.Print(absl::StrCat("warning: ", manifest_path_, " is not a batch manifest; starting a new one ",
                               "(the server still finds the jobs already submitted)"));
    return;
  }
  manifest_ = j["clips"];
  for (ClipRun& run : runs_) run.retry = std::max(0, Int(Entry(run), "retry"));
}

nlohmann::json Batch::ManifestJson() const {
  nlohmann::json clips = manifest_;  // clips of earlier runs not in DIR now are kept
  for (const ClipRun& run : runs_) {
    nlohmann::json e = {{"input", run.clip.path}, {"request_id", run.request_id}};
    if (run.job) {
      e["job_id"] = run.job->job_id;
      e["state"] = client::JobStateName(run.job->state);
    } else {
      e["job_id"] = "";
      e["state"] = run.error.empty() ? "NOT_SUBMITTED" : "NOT_ACCEPTED";
    }
    if (run.retry > 0) e["retry"] = run.retry;
    e["output"] = run.output;
    if (!run.latents.empty()) e["latents"] = run.latents;
    e["result_written"] = run.result_written;
    if (const std::string reason = run.Reason(); !reason.empty()) e["error"] = reason;
    // A run that never reached this clip keeps what the manifest knew.
    if (!run.Submitted() && run.error.empty() && clips.contains(run.clip.label)) continue;
    clips[run.clip.label] = e;
  }
  return {{"dir", o_.dir}, {"clips", clips}};
}

void Batch::WriteManifest() {
  if (!dirty_) return;
  dirty_ = false;
  const std::string tmp = manifest_path_ + ".tmp";
  absl::Status s = io::WriteTextFile(tmp, ManifestJson().dump(1) + "\n");
  std::error_code error;
  if (s.ok()) fs::rename(tmp, manifest_path_, error);
  if ((!s.ok() || error) && !manifest_warned_) {
    manifest_warned_ = true;
    status_.Print(absl::StrCat("warning: cannot write the manifest ", manifest_path_, ": ",
                               s.ok() ? error.message() : std::string(s.message())));
  }
}

absl::StatusOr<Job> Batch::FindKnownJob(const ClipRun& run) {
  const nlohmann::json& e = Entry(run);
  if (Str(e, "request_id") != run.request_id || Str(e, "job_id").empty()) {
    return absl::NotFoundError("not in the manifest");
  }
  absl::StatusOr<Job> job = client_.GetJob(Str(e, "job_id"));
  if (job.ok() && job->request_id != run.request_id) return absl::NotFoundError("another job");
  return job;
}

absl::Status Batch::Submit(ClipRun& run) {
  absl::StatusOr<std::vector<client::PointCloudFrame>> frames =
      io::ReadPointClouds(run.clip.path, {.input_fps = o_.input_fps});
  if (!frames.ok()) {
    run.error = absl::StrCat("cannot load: ", StatusText(frames.status()));  // the reader names the file
    dirty_ = true;
    return absl::OkStatus();
  }
  const std::string base_id = BatchRequestId(run.clip.label, *frames, o_.completion);
  // A manifest from other inputs or options (another base id) starts over.
  if (!absl::StartsWith(Str(Entry(run), "request_id"), base_id)) run.retry = 0;
  run.request_id = run.retry > 0 ? absl::StrCat(base_id, "-retry", run.retry) : base_id;
  absl::StatusOr<Job> known = FindKnownJob(run);
  if (!known.ok() && IsTransport(known.status())) return known.status();
  if (known.ok() && o_.retry_failed &&
      (known->state == JobState::kFailed || known->state == JobState::kCancelled)) {
    status_.Print(absl::StrCat(run.clip.label, ": job ", known->job_id, " ", client::JobStateName(known->state),
                               ": submitting it again (--retry-failed)"));
    ++run.retry;
    run.request_id = absl::StrCat(base_id, "-retry", run.retry);
    known = absl::NotFoundError("retried");
  }
  if (known.ok()) {
    // Results already written for this job (same paths, files still there).
    const nlohmann::json& entry = Entry(run);
    run.result_written = Bool(entry, "result_written") && Str(entry, "job_id") == known->job_id &&
                         Str(entry, "output") == run.output && Str(entry, "latents") == run.latents &&
                         fs::exists(run.output) && (run.latents.empty() || fs::exists(run.latents));
    run.written_before = run.result_written;
    SetJob(run, *std::move(known));
    return absl::OkStatus();
  }
  client::CompleteRequest request;
  request.frames = *std::move(frames);
  request.options = o_.completion;
  request.name = run.clip.label;
  request.request_id = run.request_id;
  absl::StatusOr<Job> job = client_.Complete(request);
  if (!job.ok()) {
    if (IsQueueFull(job.status()) || IsTransport(job.status())) return job.status();
    run.error = absl::StrCat("not accepted: ", StatusText(job.status()));
    dirty_ = true;
    return absl::OkStatus();
  }
  SetJob(run, *std::move(job));
  return absl::OkStatus();
}

absl::Status Batch::Poll(int* left_queue) {
  *left_queue = 0;
  for (ClipRun& run : runs_) {
    if (!run.Submitted() || run.Final()) continue;
    absl::StatusOr<Job> job = client_.GetJob(run.job->job_id);
    if (!job.ok()) {
      if (IsTransport(job.status())) return job.status();
      run.error = absl::StrCat("job ", run.job->job_id, ": ", StatusText(job.status()));
      dirty_ = true;
      continue;
    }
    *left_queue += run.job->state == JobState::kQueued && job->state != JobState::kQueued;
    if (job->state != run.job->state || job->progress.iteration != run.job->progress.iteration) {
      SetJob(run, *std::move(job));
    }
  }
  return absl::OkStatus();
}

// A run that has ended: its result fetched and written (with --wait), its line.
void Batch::Finish(ClipRun& run) {
  if (run.reported || !run.Final()) return;
  if (o_.wait && run.Succeeded() && !run.result_written) {
    ResultArgs a = o_.result;
    a.output = run.output;
    a.latents_output = run.latents;
    absl::StatusOr<client::JobResult> result = FetchJobResult(client_, run.job->job_id, a);
    if (result.ok()) {
      run.result_written = true;
    } else {
      run.error = absl::StrCat("result of job ", run.job->job_id, ": ", StatusText(result.status()));
    }
    dirty_ = true;
  }
  run.reported = true;
  if (!o_.wait) return;
  std::string line;
  if (run.Succeeded()) {
    line = absl::StrFormat("SUCCEEDED  %s  %s  %d it  %.1f mm -> %s", run.clip.label, run.job->job_id,
                           run.job->summary.iterations, run.job->summary.final_chamfer_mm, run.output);
    if (!run.latents.empty()) absl::StrAppend(&line, ", ", run.latents);
    if (run.written_before) absl::StrAppend(&line, " (written before)");
  } else {
    line = absl::StrCat(run.Cancelled() ? "CANCELLED" : "FAILED   ", "  ", run.clip.label, " (",
                        fs::path(run.clip.path).filename().string(), ")",
                        run.job ? absl::StrCat("  ", run.job->job_id) : "", ": ", run.Reason());
  }
  status_.Print(line);
}

void Batch::DrawStatus(const std::string& transient) {
  int done = 0, succeeded = 0, failed = 0, cancelled = 0, running = 0, queued = 0, unsent = 0;
  for (const ClipRun& run : runs_) {
    if (run.Final()) {
      ++done;
      succeeded += run.Succeeded();
      failed += run.Failed();
      cancelled += run.Cancelled();
    } else if (!run.Submitted()) {
      ++unsent;
    } else if (run.job->state == JobState::kRunning) {
      ++running;
    } else {
      ++queued;
    }
  }
  std::string text = absl::StrFormat("batch %d/%d done (%d succeeded, %d failed", done, runs_.size(), succeeded,
                                     failed);
  if (cancelled > 0) absl::StrAppend(&text, ", ", cancelled, " cancelled");
  absl::StrAppend(&text, "), ", running, " running, ", queued, " queued");
  if (unsent > 0) absl::StrAppend(&text, ", ", unsent, " to submit");
  status_.Show(text, transient);
}

int Batch::Summarize(bool timed_out) {
  status_.Done();
  int succeeded = 0, failed = 0, cancelled = 0, unfinished = 0;
  for (const ClipRun& run : runs_) {
    succeeded += run.Succeeded();
    failed += run.Failed();
    cancelled += run.Cancelled();
    unfinished += o_.wait ? !run.Final() : !run.Submitted() && run.error.empty();
  }
  if (o_.json) {
    std::printf("%s\n", ManifestJson().dump(1).c_str());
  } else if (o_.wait) {
    std::printf("batch %s: %zu %s: %d succeeded, %d failed, %d cancelled", o_.dir.c_str(), runs_.size(),
                runs_.size() == 1 ? "clip" : "clips", succeeded, failed, cancelled);
    if (unfinished > 0) std::printf(", %d not finished", unfinished);
    std::printf(" (manifest %s)\n", manifest_path_.c_str());
    for (const ClipRun& run : runs_) {
      if (!run.Failed() && !run.Cancelled()) continue;
      std::printf("  %-9s %s (%s): %s\n", run.Failed() ? "failed" : "cancelled", run.clip.label.c_str(),
                  run.clip.path.c_str(), run.Reason().c_str());
    }
  } else {
    int submitted = 0;
    for (const ClipRun& run : runs_) submitted += run.Submitted();
    std::fprintf(stderr, "submitted %d of %zu clips (manifest %s)\n", submitted, runs_.size(),
                 manifest_path_.c_str());
  }
  if (timed_out) {
    std::fprintf(stderr,
                 "%s: %d of %zu clips not %s after %.0f s (--wait-timeout-s); run the same command again "
                 "to follow them\n",
                 kProgram, unfinished, runs_.size(), o_.wait ? "finished" : "submitted", o_.wait_timeout_s);
    return program::kExitUnavailable;
  }
  if (failed > 0) return program::kExitJobFailed;
  if (cancelled > 0) return program::kExitJobCancelled;
  return program::kExitOk;
}

int Batch::Run() {
  if (absl::Status s = Prepare(); !s.ok()) return program::Fail(kProgram, s);
  const Clock::time_point start = Clock::now();
  size_t next = 0;  // the next run to submit
  double backoff_s = o_.initial_backoff_s;
  bool queue_full = false;  // submissions wait until retry_at
  Clock::time_point retry_at = Clock::now();
  bool told_queue_full = false;
  auto unreachable = [&](const absl::Status& s) {
    WriteManifest();
    status_.Done();
    return program::Fail(kProgram, absl::Status(s.code(), absl::StrCat(s.message(), " (", manifest_path_,
                                                                          " records the batch so far; run the same "
                                                                          "command again to resume)")));
  };
  while (true) {
    while (next < runs_.size() && (!queue_full || Clock::now() >= retry_at)) {
      absl::Status s = Submit(runs_[next]);
      if (IsQueueFull(s)) {
        if (!told_queue_full) {
          status_.Print(absl::StrCat("queue full (server: ", s.message(), "): the other clips are submitted as it ",
                                     "drains, retried after ", o_.initial_backoff_s, " s doubling up to ",
                                     o_.max_backoff_s, " s"));
          told_queue_full = true;
        }
        queue_full = true;
        retry_at = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(backoff_s));
        backoff_s = std::min(backoff_s * 2, o_.max_backoff_s);
        break;
      }
      if (!s.ok()) return unreachable(s);
      queue_full = false;
      backoff_s = o_.initial_backoff_s;
      if (!o_.wait && !o_.json) {  // label -> job id as each is settled (an interrupted run has shown them)
        const ClipRun& run = runs_[next];
        if (run.Submitted()) {
          std::printf("%s\t%s\t%s\n", run.clip.label.c_str(), run.job->job_id.c_str(),
                      client::JobStateName(run.job->state));
        } else {
          std::printf("%s\t-\tFAILED\t%s\n", run.clip.label.c_str(), run.Reason().c_str());
        }
        std::fflush(stdout);
      }
      ++next;
      WriteManifest();
    }
    if (o_.wait) {
      int left_queue = 0;
      if (absl::Status s = Poll(&left_queue); !s.ok()) return unreachable(s);
      if (left_queue > 0 && queue_full) retry_at = Clock::now();  // a queue slot freed: try at once
    }
    for (ClipRun& run : runs_) Finish(run);
    WriteManifest();
    bool active = false;
    for (const ClipRun& run : runs_) active |= run.Submitted() && !run.Final();
    const bool all_sent = next == runs_.size();
    std::string transient;
    if (queue_full) {
      const double left = std::chrono::duration<double>(retry_at - Clock::now()).count();
      transient = absl::StrFormat("(queue full: next submission in %.0f s)", std::max(0.0, left));
    }
    if (o_.wait) DrawStatus(transient);
    if (all_sent && (!o_.wait || !active)) break;
    if (SecondsSince(start) > o_.wait_timeout_s) return Summarize(/*timed_out=*/true);
    double sleep_s = o_.wait ? o_.poll_interval_s : 3600.0;
    if (queue_full) {
      sleep_s = std::min(sleep_s, std::chrono::duration<double>(retry_at - Clock::now()).count());
    }
    if (o_.wait && queue_full) sleep_s = std::min(sleep_s, 1.0);  // the countdown
    std::this_thread::sleep_for(std::chrono::duration<double>(std::max(0.01, sleep_s)));
  }
  return Summarize(/*timed_out=*/false);
}

}  // namespace

absl::StatusOr<std::vector<BatchClip>> FindBatchClips(const std::string& dir) {
  std::error_code error;
  if (!fs::exists(dir, error)) return absl::NotFoundError(absl::StrCat(dir, ": no such folder (--batch)"));
  if (!fs::is_directory(dir, error)) {
    return absl::InvalidArgumentError(absl::StrCat(dir, ": not a folder (--batch takes a folder of clips: ",
                                                   "*.npz point clouds and/or subfolders of .ply / .xyz frames)"));
  }
  std::vector<fs::path> entries;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, error)) entries.push_back(entry.path());
  if (error) return absl::PermissionDeniedError(absl::StrCat(dir, ": cannot list the folder: ", error.message()));
  std::sort(entries.begin(), entries.end());
  std::vector<BatchClip> clips;
  std::set<std::string> labels;
  for (const fs::path& path : entries) {
    const std::string name = path.filename().string();
    if (name.empty() || name[0] == '.') continue;
    bool clip = false;
    if (fs::is_directory(path, error)) {
      for (const fs::directory_entry& f : fs::directory_iterator(path, error)) {
        if (IsFrameFile(f.path()) && !f.is_directory()) {
          clip = true;
          break;
        }
      }
    } else {
      clip = io::Extension(name) == "npz" && !IsBatchOutput(name);
    }
    if (!clip) continue;
    std::string label = fs::is_directory(path, error) ? name : path.stem().string();
    if (!labels.insert(label).second) label = name;  // "walk" (a folder) and "walk.npz"
    labels.insert(label);
    clips.push_back({label, path.string()});
  }
  if (clips.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        dir, entries.empty() ? ": the folder is empty" : ": no clips in the folder",
        " (--batch takes *.npz point clouds and/or subfolders of .ply / .xyz frames, one clip each)"));
  }
  return clips;
}

std::string BatchRequestId(const std::string& label, const std::vector<client::PointCloudFrame>& frames,
                           const client::CompletionOptions& options) {
  Fnv1a h;
  h.Add(std::string("motionprior-batch-1"));
  h.Add(label);
  h.Add(OptionsText(options));
  const uint64_t count = frames.size();
  h.Add(&count, sizeof(count));
  for (const client::PointCloudFrame& f : frames) {
    h.Add(&f.timestamp_s, sizeof(f.timestamp_s));
    const uint64_t n = f.points_m.size();
    h.Add(&n, sizeof(n));
    h.Add(f.points_m.data(), f.points_m.size() * sizeof(float));
  }
  return absl::StrFormat("batch-%016" PRIx64, h.hash());
}

int RunBatchComplete(const client::MotionPriorClient& client, const BatchCompleteOptions& options) {
  Batch batch(client, options);
  return batch.Run();
}

}  // namespace motionprior::cli
