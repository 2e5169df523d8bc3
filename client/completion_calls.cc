// MotionPriorClient's completion-job calls (motionprior.v1.MotionCompletion)
// and the FrameUploader stream.
#include <cstdio>
#include <random>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "client/client_impl.h"
#include "client/motionprior_client.h"
#include "client/wire.h"

namespace motionprior::client {
namespace {

std::string NewRequestId() {
  thread_local std::mt19937_64 random(std::random_device{}());
  char text[40];
  std::snprintf(text, sizeof(text), "req-%016llx%016llx", static_cast<unsigned long long>(random()),
                static_cast<unsigned long long>(random()));
  return text;
}

// Bytes a frame takes on the wire, near enough to cut chunks.
int64_t FrameBytes(const PointCloudFrame& frame) { return static_cast<int64_t>(frame.points_m.size()) * 4 + 32; }

// Everything but the frames, with a request_id (made when the caller gave none).
v1::CompleteRequest RequestHeader(const CompleteRequest& in) {
  v1::CompleteRequest header;
  ToProto(in.options, header.mutable_options());
  header.set_name(in.name);
  header.set_request_id(in.request_id.empty() ? NewRequestId() : in.request_id);
  return header;
}

// The messages of an UploadPointClouds stream: the first carries the
// request, every one a chunk of frames, the final one `last`.
class ChunkBuffer {
 public:
  ChunkBuffer(v1::CompleteRequest header, const UploadOptions& upload) : upload_(upload) {
    *message_.mutable_request() = std::move(header);
  }
  void Add(const PointCloudFrame& frame) {
    ToProto(frame, message_.add_frames());
    bytes_ += FrameBytes(frame);
  }
  bool full() const { return message_.frames_size() >= upload_.chunk_frames || bytes_ >= upload_.chunk_bytes; }
  // False when the stream is broken (the server ended it: Finish says why).
  // The final message (`last`; possibly without frames) also closes our side.
  bool Send(grpc::ClientWriter<v1::UploadPointCloudsRequest>* writer, bool last = false) {
    grpc::WriteOptions options;
    if (last) {
      message_.set_last(true);
      options.set_last_message();
    }
    const bool ok = writer->Write(message_, options);
    message_.Clear();
    bytes_ = 0;
    return ok;
  }

 private:
  const UploadOptions upload_;
  v1::UploadPointCloudsRequest message_;
  int64_t bytes_ = 0;
};

absl::Status CheckUploadOptions(const UploadOptions& upload) {
  if (upload.chunk_frames < 1 || upload.chunk_bytes < 1) {
    return absl::InvalidArgumentError("upload: chunk_frames and chunk_bytes must be >= 1");
  }
  return absl::OkStatus();
}

}  // namespace

const char* JobStateName(JobState state) {
  switch (state) {
    case JobState::kQueued:
      return "QUEUED";
    case JobState::kRunning:
      return "RUNNING";
    case JobState::kSucceeded:
      return "SUCCEEDED";
    case JobState::kFailed:
      return "FAILED";
    case JobState::kCancelled:
      return "CANCELLED";
    default:
      return "UNSPECIFIED";
  }
}

absl::StatusOr<JobState> ParseJobState(const std::string& name) {
  const std::string upper = absl::AsciiStrToUpper(name);
  for (JobState s : {JobState::kQueued, JobState::kRunning, JobState::kSucceeded, JobState::kFailed,
                     JobState::kCancelled}) {
    if (upper == JobStateName(s)) return s;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("job state \"", name, "\": expected queued, running, succeeded, failed or cancelled"));
}

bool IsFinal(JobState state) {
  return state == JobState::kSucceeded || state == JobState::kFailed || state == JobState::kCancelled;
}

absl::StatusOr<Job> MotionPriorClient::Complete(const CompleteRequest& in, const CallOptions& call,
                                                const UploadOptions& upload) const {
  if (absl::Status s = CheckUploadOptions(upload); !s.ok()) return s;
  int64_t bytes = 0;
  for (const PointCloudFrame& frame : in.frames) bytes += FrameBytes(frame);
  const v1::CompleteRequest header = RequestHeader(in);  // One request_id for every attempt.
  v1::Job response;
  absl::Status s;
  if (bytes <= upload.chunk_bytes) {
    v1::CompleteRequest request = header;
    for (const PointCloudFrame& frame : in.frames) ToProto(frame, request.add_frames());
    s = impl_->Call(call, true, [&](grpc::ClientContext* c) { return impl_->jobs->Complete(c, request, &response); });
  } else {
    s = impl_->Call(call, true, [&](grpc::ClientContext* c) {
      std::unique_ptr<grpc::ClientWriter<v1::UploadPointCloudsRequest>> writer =
          impl_->jobs->UploadPointClouds(c, &response);
      ChunkBuffer chunk(header, upload);
      bool ok = true;
      for (size_t f = 0; f < in.frames.size() && ok; ++f) {
        chunk.Add(in.frames[f]);
        if (chunk.full()) ok = chunk.Send(writer.get());
      }
      if (ok) chunk.Send(writer.get(), /*last=*/true);
      return writer->Finish();
    });
  }
  if (!s.ok()) return s;
  return FromProto(response);
}

struct FrameUploader::State {
  grpc::ClientContext context;
  v1::Job response;
  std::unique_ptr<grpc::ClientWriter<v1::UploadPointCloudsRequest>> writer;
  std::optional<ChunkBuffer> chunk;
  int64_t frames = 0;
  bool finished = false;
  absl::Status broken;  // The server's status once the stream broke.
};

FrameUploader::FrameUploader(std::unique_ptr<State> state) : state_(std::move(state)) {}

FrameUploader::~FrameUploader() {
  if (state_->finished) return;
  state_->context.TryCancel();  // Abandoned: the server creates no job.
  state_->writer->Finish();
}

int64_t FrameUploader::frames_written() const { return state_->frames; }

absl::Status FrameUploader::SendChunk() {
  if (state_->chunk->Send(state_->writer.get())) return absl::OkStatus();
  state_->finished = true;
  state_->broken = FromGrpc(state_->writer->Finish());
  if (state_->broken.ok()) state_->broken = absl::UnavailableError("the upload stream closed early");
  return state_->broken;
}

absl::Status FrameUploader::Write(const PointCloudFrame& frame) {
  if (state_->finished) {
    return state_->broken.ok() ? absl::FailedPreconditionError("the upload is finished") : state_->broken;
  }
  state_->chunk->Add(frame);
  ++state_->frames;
  return state_->chunk->full() ? SendChunk() : absl::OkStatus();
}

absl::StatusOr<Job> FrameUploader::Finish() {
  if (state_->finished) {
    return state_->broken.ok() ? absl::FailedPreconditionError("the upload is finished") : state_->broken;
  }
  state_->chunk->Send(state_->writer.get(), /*last=*/true);
  state_->finished = true;
  if (absl::Status s = FromGrpc(state_->writer->Finish()); !s.ok()) return s;
  return FromProto(state_->response);
}

absl::StatusOr<std::unique_ptr<FrameUploader>> MotionPriorClient::StartUpload(const CompleteRequest& request,
                                                                              const UploadOptions& upload,
                                                                              const CallOptions& call) const {
  if (absl::Status s = CheckUploadOptions(upload); !s.ok()) return s;
  auto state = std::make_unique<FrameUploader::State>();
  impl_->Prepare(&state->context, call, DeadlineIn(call.timeout_s > 0 ? call.timeout_s : impl_->options.timeout_s));
  state->writer = impl_->jobs->UploadPointClouds(&state->context, &state->response);
  state->chunk.emplace(RequestHeader(request), upload);
  std::unique_ptr<FrameUploader> uploader(new FrameUploader(std::move(state)));
  for (const PointCloudFrame& frame : request.frames) {
    if (absl::Status s = uploader->Write(frame); !s.ok()) return s;
  }
  return uploader;
}

absl::StatusOr<Job> MotionPriorClient::GetJob(const std::string& job_id, const CallOptions& call) const {
  v1::GetJobRequest request;
  request.set_job_id(job_id);
  v1::Job response;
  absl::Status s = impl_->Call(call, true, [&](grpc::ClientContext* c) { return impl_->jobs->GetJob(c, request, &response); });
  if (!s.ok()) return s;
  return FromProto(response);
}

absl::StatusOr<JobList> MotionPriorClient::ListJobs(const ListJobsRequest& in, const CallOptions& call) const {
  v1::ListJobsRequest request;
  for (JobState state : in.states) request.add_states(ToProto(state));
  request.set_page_size(in.page_size);
  request.set_page_token(in.page_token);
  v1::ListJobsResponse response;
  absl::Status s =
      impl_->Call(call, true, [&](grpc::ClientContext* c) { return impl_->jobs->ListJobs(c, request, &response); });
  if (!s.ok()) return s;
  JobList out;
  for (const v1::Job& job : response.jobs()) out.jobs.push_back(FromProto(job));
  out.next_page_token = response.next_page_token();
  return out;
}

absl::StatusOr<Job> MotionPriorClient::WaitJob(const std::string& job_id, const CallOptions& call) const {
  v1::WaitJobRequest request;
  request.set_job_id(job_id);
  v1::Job response;
  absl::Status s = impl_->Call(call, true, [&](grpc::ClientContext* c) { return impl_->jobs->WaitJob(c, request, &response); });
  if (!s.ok()) return s;
  return FromProto(response);
}

absl::StatusOr<Job> MotionPriorClient::CancelJob(const std::string& job_id, const CallOptions& call) const {
  v1::CancelJobRequest request;
  request.set_job_id(job_id);
  v1::Job response;
  absl::Status s =
      impl_->Call(call, true, [&](grpc::ClientContext* c) { return impl_->jobs->CancelJob(c, request, &response); });
  if (!s.ok()) return s;
  return FromProto(response);
}

absl::StatusOr<Job> MotionPriorClient::WatchJob(const std::string& job_id,
                                                const std::function<bool(const Job&)>& on_update,
                                                double max_updates_per_s, const CallOptions& call) const {
  v1::WatchJobRequest request;
  request.set_job_id(job_id);
  request.set_max_updates_per_s(max_updates_per_s);
  std::optional<Job> last;
  bool stopped = false;
  // A retry after UNAVAILABLE starts a new watch: updates may repeat.
  absl::Status s = impl_->Call(call, true, [&](grpc::ClientContext* c) {
    std::unique_ptr<grpc::ClientReader<v1::Job>> reader = impl_->jobs->WatchJob(c, request);
    v1::Job message;
    while (!stopped && reader->Read(&message)) {
      last = FromProto(message);
      if (!on_update(*last)) {
        stopped = true;
        c->TryCancel();
      }
    }
    return reader->Finish();
  });
  if (stopped) return absl::CancelledError("the watch was stopped by its caller");
  if (!s.ok()) return s;
  if (!last || !IsFinal(last->state)) return absl::UnknownError("the watch ended before the job finished");
  return *last;
}

absl::StatusOr<JobResult> MotionPriorClient::GetJobResult(const std::string& job_id, const JobResultRequest& in,
                                                          const CallOptions& call) const {
  v1::GetJobResultRequest request;
  request.set_job_id(job_id);
  request.mutable_timestamps_s()->Assign(in.timestamps_s.begin(), in.timestamps_s.end());
  request.set_fps(in.fps);
  ToProto(in.outputs, request.mutable_outputs());
  v1::JobResult response;
  absl::Status s =
      impl_->Call(call, true, [&](grpc::ClientContext* c) { return impl_->jobs->GetJobResult(c, request, &response); });
  if (!s.ok()) return s;
  JobResult out;
  out.job = FromProto(response.job());
  out.latents = FromProto(response.latents());
  if (response.has_decoded()) out.decoded = FromProto(response.decoded());
  return out;
}

absl::StatusOr<CompletionInfo> MotionPriorClient::GetCompletionInfo(const CallOptions& call) const {
  v1::CompletionInfo response;
  absl::Status s = impl_->Call(call, true, [&](grpc::ClientContext* c) {
    return impl_->jobs->GetCompletionInfo(c, v1::GetCompletionInfoRequest(), &response);
  });
  if (!s.ok()) return s;
  return FromProto(response);
}

}  // namespace motionprior::client
