#include "client/motionprior_client.h"

#include <grpcpp/create_channel.h>
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <chrono>
#include <random>
#include <thread>
#include <tuple>

#include "absl/strings/str_cat.h"
#include "core/io/plain_files.h"
#include "client/client_impl.h"
#include "client/wire.h"

namespace motionprior::client {

int64_t FloatArray::NumElements() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

const char* RotationFormatName(RotationFormat format) {
  switch (format) {
    case RotationFormat::kAxisAngle:
      return "axis_angle";
    case RotationFormat::kMatrix:
      return "matrix";
    default:
      return "6d";
  }
}

absl::StatusOr<RotationFormat> ParseRotationFormat(const std::string& name) {
  if (name == "6d" || name == "six_d") return RotationFormat::kSixD;
  if (name == "axis_angle" || name == "aa") return RotationFormat::kAxisAngle;
  if (name == "matrix") return RotationFormat::kMatrix;
  return absl::InvalidArgumentError(absl::StrCat("rotation format \"", name, "\": expected 6d, axis_angle or matrix"));
}

const char* SamplePriorName(SamplePrior prior) {
  switch (prior) {
    case SamplePrior::kLearned:
      return "learned";
    case SamplePrior::kGaussian:
      return "gaussian";
    default:
      return "default";
  }
}

absl::StatusOr<SamplePrior> ParseSamplePrior(const std::string& name) {
  if (name == "default") return SamplePrior::kDefault;
  if (name == "learned") return SamplePrior::kLearned;
  if (name == "gaussian") return SamplePrior::kGaussian;
  return absl::InvalidArgumentError(absl::StrCat("prior \"", name, "\": expected default, learned or gaussian"));
}

int RotationWidth(RotationFormat format) {
  return format == RotationFormat::kAxisAngle ? 3 : format == RotationFormat::kMatrix ? 9 : 6;
}

const char* HealthStatusName(HealthStatus status) {
  switch (status) {
    case HealthStatus::kServing:
      return "SERVING";
    case HealthStatus::kNotServing:
      return "NOT_SERVING";
    case HealthStatus::kServiceUnknown:
      return "SERVICE_UNKNOWN";
    default:
      return "UNKNOWN";
  }
}

absl::Status ClientOptions::Validate() const {
  if (target.empty()) return absl::InvalidArgumentError("target: must be host:port");
  if (!(timeout_s > 0)) return absl::InvalidArgumentError("timeout_s: must be > 0");
  if (max_attempts < 1) return absl::InvalidArgumentError("max_attempts: must be >= 1");
  if (!(initial_backoff_s >= 0 && backoff_multiplier >= 1 && max_backoff_s >= initial_backoff_s)) {
    return absl::InvalidArgumentError("backoff: need initial_backoff_s >= 0, backoff_multiplier >= 1, "
                                      "max_backoff_s >= initial_backoff_s");
  }
  if (max_message_bytes < 1024) return absl::InvalidArgumentError("max_message_bytes: must be >= 1024");
  if (!tls.enabled && (!tls.ca_file.empty() || !tls.cert_file.empty() || !tls.key_file.empty())) {
    return absl::InvalidArgumentError("tls: certificate files given but tls.enabled is false (--tls)");
  }
  for (const char c : bearer_token) {
    // gRPC refuses such metadata values at send time with a less clear error.
    if (c < 0x20 || c > 0x7e) return absl::InvalidArgumentError("bearer_token: only printable ASCII is allowed");
  }
  if (tls.cert_file.empty() != tls.key_file.empty()) {
    return absl::InvalidArgumentError("tls: cert_file and key_file go together (the client's certificate and key)");
  }
  return absl::OkStatus();
}

namespace {

// Plaintext, or TLS from the PEM files `tls` names (errors name the file).
absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> Credentials(const ClientTls& tls) {
  if (!tls.enabled) return grpc::InsecureChannelCredentials();
  grpc::SslCredentialsOptions options;
  for (auto [path, field, out] : {std::tuple{&tls.ca_file, "ca_file", &options.pem_root_certs},
                                  std::tuple{&tls.cert_file, "cert_file", &options.pem_cert_chain},
                                  std::tuple{&tls.key_file, "key_file", &options.pem_private_key}}) {
    if (path->empty()) continue;
    absl::StatusOr<std::string> text = io::ReadTextFile(*path);
    if (!text.ok()) return absl::Status(text.status().code(), absl::StrCat("tls.", field, ": ", text.status().message()));
    *out = *std::move(text);
  }
  return grpc::SslCredentials(options);
}

}  // namespace

MotionPriorClient::MotionPriorClient(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MotionPriorClient::~MotionPriorClient() = default;

absl::StatusOr<std::unique_ptr<MotionPriorClient>> MotionPriorClient::Connect(const ClientOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(options.max_message_bytes);
  args.SetMaxSendMessageSize(options.max_message_bytes);
  if (options.own_connection) args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  // Reconnect at the pace of our own retries: gRPC's default reconnect
  // backoff (1 s growing to 120 s) would make every retry of a call fail fast
  // while a server restarts.
  const int initial_ms = std::max(20, static_cast<int>(options.initial_backoff_s * 1000));
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, initial_ms);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, initial_ms);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, std::max(initial_ms, static_cast<int>(options.max_backoff_s * 1000)));
  if (!options.tls.server_name.empty()) args.SetSslTargetNameOverride(options.tls.server_name);
  absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> credentials = Credentials(options.tls);
  if (!credentials.ok()) return credentials.status();
  impl->channel = grpc::CreateCustomChannel(options.target, *credentials, args);
  if (impl->channel == nullptr) return absl::InvalidArgumentError(absl::StrCat("target ", options.target, ": bad"));
  impl->stub = v1::MotionPrior::NewStub(impl->channel);
  impl->health = grpc::health::v1::Health::NewStub(impl->channel);
  impl->jobs = v1::MotionCompletion::NewStub(impl->channel);
  return std::unique_ptr<MotionPriorClient>(new MotionPriorClient(std::move(impl)));
}

absl::StatusOr<ModelInfo> MotionPriorClient::GetModelInfo(const CallOptions& call) const {
  v1::ModelInfo response;
  absl::Status s = impl_->Call(call, true, [&](grpc::ClientContext* c) {
    return impl_->stub->GetModelInfo(c, v1::GetModelInfoRequest(), &response);
  });
  if (!s.ok()) return s;
  return FromProto(response);
}

absl::StatusOr<HealthStatus> MotionPriorClient::Health(const std::string& service, const CallOptions& call) const {
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  absl::Status s = impl_->Call(call, false, [&](grpc::ClientContext* c) {
    return impl_->health->Check(c, request, &response);
  });
  if (absl::IsNotFound(s)) return HealthStatus::kServiceUnknown;
  if (!s.ok()) return s;
  switch (response.status()) {
    case grpc::health::v1::HealthCheckResponse::SERVING:
      return HealthStatus::kServing;
    case grpc::health::v1::HealthCheckResponse::NOT_SERVING:
      return HealthStatus::kNotServing;
    case grpc::health::v1::HealthCheckResponse::SERVICE_UNKNOWN:
      return HealthStatus::kServiceUnknown;
    default:
      return HealthStatus::kUnknown;
  }
}

absl::StatusOr<Latents> MotionPriorClient::Encode(const PoseSequence& motion, const CallOptions& call) const {
  v1::EncodeRequest request;
  ToProto(motion, request.mutable_motion());
  v1::EncodeResponse response;
  absl::Status s = impl_->Call(call, true, [&](grpc::ClientContext* c) { return impl_->stub->Encode(c, request, &response); });
  if (!s.ok()) return s;
  return FromProto(response.latents());
}

absl::StatusOr<EncodeResult> MotionPriorClient::Encode(const PoseSequence& motion, const EncodeRefinement& refinement,
                                                       const CallOptions& call) const {
  v1::EncodeRequest request;
  ToProto(motion, request.mutable_motion());
  request.mutable_refinement()->set_max_iterations(refinement.max_iterations);
  request.mutable_refinement()->set_max_milliseconds(refinement.max_milliseconds);
  v1::EncodeResponse response;
  absl::Status s = impl_->Call(call, true, [&](grpc::ClientContext* c) { return impl_->stub->Encode(c, request, &response); });
  if (!s.ok()) return s;
  return EncodeResult{FromProto(response.latents()), FromProto(response.report())};
}

absl::StatusOr<DecodedMotion> MotionPriorClient::Decode(const Latents& latents, const std::vector<double>& timestamps_s,
                                                        const DecodeOutputs& outputs, const CallOptions& call) const {
  v1::DecodeRequest request;
  ToProto(latents, request.mutable_latents());
  request.mutable_timestamps_s()->Assign(timestamps_s.begin(), timestamps_s.end());
  ToProto(outputs, request.mutable_outputs());
  v1::DecodeResponse response;
  absl::Status s = impl_->Call(call, true, [&](grpc::ClientContext* c) { return impl_->stub->Decode(c, request, &response); });
  if (!s.ok()) return s;
  return FromProto(response.decoded());
}

absl::StatusOr<DecodedMotion> MotionPriorClient::DecodeAtFps(const Latents& latents, double fps,
                                                             const DecodeOutputs& outputs,
                                                             const CallOptions& call) const {
  v1::DecodeRequest request;
  ToProto(latents, request.mutable_latents());
  request.set_fps(fps);
  ToProto(outputs, request.mutable_outputs());
  v1::DecodeResponse response;
  absl::Status s = impl_->Call(call, true, [&](grpc::ClientContext* c) { return impl_->stub->Decode(c, request, &response); });
  if (!s.ok()) return s;
  return FromProto(response.decoded());
}

absl::StatusOr<SampleResult> MotionPriorClient::Sample(const SampleRequest& in, const CallOptions& call) const {
  v1::SampleRequest request;
  request.set_count(in.count);
  request.set_duration_s(in.duration_s);
  request.set_seed(in.seed);
  if (in.temperature) request.set_temperature(*in.temperature);
  request.set_decode_fps(in.decode_fps);
  ToProto(in.decode_outputs, request.mutable_decode_outputs());
  request.set_prior(ToProto(in.prior));
  for (float b : in.betas) request.add_betas(b);
  if (in.given_z) ToProto(*in.given_z, request.mutable_given_z());
  if (in.continue_from) ToProto(*in.continue_from, request.mutable_continue_from());
  if (in.continue_fit_iterations) request.set_continue_fit_iterations(*in.continue_fit_iterations);
  if (!in.ground) request.set_ground(false);
  v1::SampleResponse response;
  absl::Status s = impl_->Call(call, true, [&](grpc::ClientContext* c) { return impl_->stub->Sample(c, request, &response); });
  if (!s.ok()) return s;
  SampleResult out;
  for (const v1::Latents& l : response.latents()) out.latents.push_back(FromProto(l));
  for (const v1::DecodedMotion& d : response.decoded()) out.decoded.push_back(FromProto(d));
  out.prior = FromProto(response.prior());
  out.sequence_prior_version = response.sequence_prior_version();
  return out;
}

}  // namespace motionprior::client
