#include "server/server.h"

#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/security/server_credentials.h>
#include <grpcpp/server_builder.h>
#include <signal.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/completion/completion.h"
#include "core/io/plain_files.h"
#include "core/util/status_macros.h"
#include "server/completion_runner.h"
#include "server/reflection_service.h"
#include "server/rpc_metrics_interceptor.h"
#include "server/unparsable_request_interceptor.h"

namespace motionprior::server {
namespace {

int Cores() { return std::max(1u, std::thread::hardware_concurrency()); }

JobManagerOptions JobOptions(const CompletionConfig& c) {
  JobManagerOptions options;
  options.workers = c.workers;
  options.nice = c.nice;
  options.queue_capacity = c.queue_capacity;
  options.retention_s = c.retention_s;
  options.max_attempts = c.max_attempts;
  options.store_retry_s = c.store_retry_s;
  options.lease_s = c.lease_s;
  return options;
}

// The completer for `runtime`: with the configured init encoder when its file
// is there (a missing or unusable one is a warning: completion then starts
// from z_init = 0). Sets `init_encoder` to the file actually loaded.
absl::StatusOr<std::shared_ptr<const completion::MotionCompleter>> LoadCompleter(
    const model::MotionPriorRuntime& runtime, const std::string& path, std::string* init_encoder) {
  init_encoder->clear();
  if (!path.empty() && std::filesystem::exists(path)) {
    absl::StatusOr<std::unique_ptr<completion::MotionCompleter>> with_encoder =
        completion::MotionCompleter::Load(&runtime, path);
    if (with_encoder.ok()) {
      *init_encoder = path;
      return std::shared_ptr<const completion::MotionCompleter>(std::move(*with_encoder));
    }
    spdlog::warn("completion: cannot use the init encoder {}: {}; completing without it (z_init = 0)", path,
                 std::string(with_encoder.status().message()));
  } else if (!path.empty()) {
    spdlog::warn("completion: no init encoder at {}; completing without it (z_init = 0: slower, less accurate)", path);
  }
  MP_ASSIGN_OR_RETURN(std::unique_ptr<completion::MotionCompleter> completer,
                      completion::MotionCompleter::Load(&runtime, ""));
  return std::shared_ptr<const completion::MotionCompleter>(std::move(completer));
}

// The learned sequence prior for Sample when its file is there and fits the
// runtime's prior; otherwise a warning, and Sample draws from N(0, I).
void LoadSequencePrior(const std::string& path, model::MotionPriorRuntime* runtime) {
  if (path.empty()) return;
  if (!std::filesystem::exists(path)) {
    spdlog::warn("sample: no sequence prior at {}; Sample draws from N(0, I) (incoherent motion)", path);
    return;
  }
  if (absl::Status loaded = runtime->LoadSequencePrior(path); !loaded.ok()) {
    spdlog::warn("sample: cannot use the sequence prior {}: {}; Sample draws from N(0, I)", path,
                 std::string(loaded.message()));
    return;
  }
  spdlog::info("sample: sequence prior {} ({})", path, runtime->sequence_prior_metadata().version);
}

// Plaintext, or TLS (mutual when a client CA is given) from the PEM files
// named in `tls`; a file that cannot be read is an error naming it.
absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> Credentials(const ServerConfig& config) {
  const TlsConfig& tls = config.tls;
  if (!tls.enabled()) {
    if (!IsLoopbackAddress(config.address)) {
      spdlog::warn("serving PLAINTEXT on {}, reachable from other machines (allow_insecure): anyone on the network "
                   "can call it and read the traffic{}; give tls.cert_file and tls.key_file for TLS",
                   config.address, config.token_file.empty() ? "" : ", bearer tokens included");
    }
    return grpc::InsecureServerCredentials();
  }
  const auto read = [](const std::string& path, const char* field) -> absl::StatusOr<std::string> {
    absl::StatusOr<std::string> text = io::ReadTextFile(path);
    if (!text.ok()) return absl::Status(text.status().code(), absl::StrCat("tls.", field, ": ", text.status().message()));
    return text;
  };
  grpc::SslServerCredentialsOptions options(tls.client_ca_file.empty()
                                                ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                                                : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
  MP_ASSIGN_OR_RETURN(pair.private_key, read(tls.key_file, "key_file"));
  MP_ASSIGN_OR_RETURN(pair.cert_chain, read(tls.cert_file, "cert_file"));
  options.pem_key_cert_pairs.push_back(std::move(pair));
  if (!tls.client_ca_file.empty()) {
    MP_ASSIGN_OR_RETURN(options.pem_root_certs, read(tls.client_ca_file, "client_ca_file"));
  }
  return grpc::SslServerCredentials(options);
}

}  // namespace

MotionPriorServer::MotionPriorServer(const ServerConfig& config, std::unique_ptr<TokenAuthenticator> auth)
    : config_(config),
      auth_(std::move(auth)),
      limiter_(config.ResolvedWorkers(Cores()), config.ResolvedTorchThreads(Cores()), config.large_workers),
      service_(config.limits, &limiter_, auth_.get()) {}

MotionPriorServer::~MotionPriorServer() { Shutdown(0); }

absl::StatusOr<std::unique_ptr<MotionPriorServer>> MotionPriorServer::Start(const ServerConfig& config) {
  MP_RETURN_IF_ERROR(config.Validate());
  spdlog::set_level(spdlog::level::from_str(config.log_level));
  std::unique_ptr<TokenAuthenticator> auth = std::make_unique<TokenAuthenticator>();
  if (!config.token_file.empty()) {
    MP_ASSIGN_OR_RETURN(auth, TokenAuthenticator::FromFile(config.token_file));
  }
  std::unique_ptr<MotionPriorServer> server(new MotionPriorServer(config, std::move(auth)));
  MP_ASSIGN_OR_RETURN(server->job_store_, JobStore::Open(config.completion.store));
  JobManagerOptions job_options = JobOptions(config.completion);
  job_options.on_end = [metrics = server->metrics_.get()](const v1::Job& job) { metrics->JobEnded(job); };
  MP_ASSIGN_OR_RETURN(server->jobs_, JobManager::Open(server->job_store_.get(), job_options));
  server->metrics_->Watch(&server->limiter_, server->jobs_.get());
  server->completion_service_ = std::make_unique<CompletionService>(config.completion, config.limits,
                                                                    server->jobs_.get(), &server->limiter_,
                                                                    server->auth_.get());
  MP_ASSIGN_OR_RETURN(server->reflection_,
                      ReflectionService::Create({kServiceName, kCompletionServiceName, "grpc.health.v1.Health"},
                                                server->auth_.get()));
  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  MP_ASSIGN_OR_RETURN(std::shared_ptr<grpc::ServerCredentials> credentials, Credentials(config));
  builder.AddListeningPort(config.address, credentials, &server->port_);
  builder.RegisterService(&server->service_);
  builder.RegisterService(server->completion_service_.get());
  server->reflection_->RegisterOn(&builder);
  const int max_bytes = static_cast<int>(config.limits.max_message_bytes);
  builder.SetMaxReceiveMessageSize(max_bytes);
  builder.SetMaxSendMessageSize(max_bytes);
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(std::make_unique<UnparsableRequestInterceptorFactory>());
  interceptors.push_back(std::make_unique<RpcMetricsInterceptorFactory>(server->metrics_.get()));  // Sees the final status.
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  // Keepalive: ping idle connections every keepalive_time_ms (milliseconds),
  // drop them when a ping is not answered within keepalive_timeout_ms.
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, config.keepalive_time_ms);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, config.keepalive_timeout_ms);
  server->server_ = builder.BuildAndStart();
  if (server->server_ == nullptr || server->port_ == 0) {
    return absl::UnavailableError(absl::StrCat("cannot listen on ", config.address, " (in use or not an address)"));
  }
  if (!config.metrics_address.empty()) {
    MP_ASSIGN_OR_RETURN(server->metrics_http_,
                        MetricsHttpServer::Start({.address = config.metrics_address},
                                                 [metrics = server->metrics_.get()] { return metrics->Render(); }));
    spdlog::info("metrics on port {} (HTTP GET /metrics)", server->metrics_http_->port());
  }
  grpc::HealthCheckServiceInterface* health = server->server_->GetHealthCheckService();
  health->SetServingStatus(false);  // Everything NOT_SERVING until SetModel.
  health->SetServingStatus(kServiceName, false);
  health->SetServingStatus(kCompletionServiceName, false);
  const CompletionConfig& c = config.completion;
  spdlog::info("listening on port {} ({}{}; {} workers x {} torch threads, {} of them for large calls; completion: {} "
               "workers x {} torch threads at nice {}, queue {}); health NOT_SERVING until the model is loaded",
               server->port_,
               !config.tls.enabled()               ? "plaintext"
               : config.tls.client_ca_file.empty() ? "TLS"
                                                   : "mutual TLS",
               server->auth_->enabled() ? ", bearer tokens" : "", server->limiter_.workers(), server->limiter_.torch_threads(),
               server->limiter_.large_workers(), c.workers, c.torch_threads, c.nice, c.queue_capacity);
  return server;
}

void MotionPriorServer::SetModel(std::shared_ptr<const model::MotionPriorRuntime> runtime) {
  service_.SetModel(runtime);
  metrics_->ModelLoaded(runtime->metadata().model_version,
                        runtime->has_sequence_prior() ? runtime->sequence_prior_metadata().version : "",
                        runtime->body_model().name());
  grpc::HealthCheckServiceInterface* health = server_->GetHealthCheckService();
  std::string init_encoder;
  absl::StatusOr<std::shared_ptr<const completion::MotionCompleter>> completer =
      LoadCompleter(*runtime, config_.completion.init_encoder, &init_encoder);
  if (completer.ok()) {
    jobs_->Start(MakeCompletionRunner(runtime, *completer, config_.completion));
    completion_service_->SetModel(runtime, init_encoder);
    health->SetServingStatus(kCompletionServiceName, true);
  } else {
    spdlog::error("completion unavailable: {}", std::string(completer.status().message()));
  }
  health->SetServingStatus(true);
  health->SetServingStatus(kServiceName, true);
}

void MotionPriorServer::ReloadTokens() {
  if (!auth_->enabled()) {
    spdlog::info("SIGHUP: no token file to re-read");
    return;
  }
  absl::StatusOr<size_t> tokens = auth_->Reload();
  if (tokens.ok()) {
    spdlog::info("SIGHUP: token file {} re-read: {} tokens", config_.token_file, *tokens);
  } else {
    spdlog::error("SIGHUP: {}; the previous tokens stay in force", std::string(tokens.status().message()));
  }
}

void MotionPriorServer::Shutdown(double grace_s) {
  std::lock_guard<std::mutex> lock(shutdown_mutex_);
  if (shut_down_ || server_ == nullptr) return;
  shut_down_ = true;
  // Health first, so load balancers stop sending before the port closes.
  server_->GetHealthCheckService()->Shutdown();
  const auto deadline = std::chrono::system_clock::now() +
                        std::chrono::microseconds(static_cast<int64_t>(grace_s * 1e6));
  // Jobs first: their waiters and watchers return, running jobs get the grace.
  jobs_->Stop(deadline);
  server_->Shutdown(deadline);
}

void MotionPriorServer::Wait() {
  if (server_ != nullptr) server_->Wait();
}

absl::Status RunServer(const ServerConfig& config) {
  // SIGTERM / SIGINT are taken by a dedicated thread with sigwait; block them
  // here so that every thread started later inherits the mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);   // Re-read the token file.
  sigaddset(&signals, SIGUSR2);  // RunServer's own wake-up call to the signal thread.
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  for (const std::string& path : {config.checkpoint, config.body_model}) {
    if (!std::filesystem::exists(path)) {
      return absl::NotFoundError(absl::StrCat(path, ": not found. The server needs a trained checkpoint (--checkpoint,"
                                              " default models/prior.ckpt, made by motionprior-train) and its body "
                                              "model (--body-model, default models/open_body.npz)"));
    }
  }
  MP_ASSIGN_OR_RETURN(std::unique_ptr<MotionPriorServer> server, MotionPriorServer::Start(config));
  std::thread signal_thread([&server, &signals, grace = config.shutdown_grace_s] {
    int signal = 0;
    while (sigwait(&signals, &signal) == 0 && signal == SIGHUP) server->ReloadTokens();
    if (signal == SIGUSR2) return;  // Woken up by RunServer itself.
    spdlog::info("signal {}: shutting down (grace {} s)", signal, grace);
    server->Shutdown(grace);
  });
  const auto load_start = std::chrono::steady_clock::now();
  absl::StatusOr<std::unique_ptr<model::MotionPriorRuntime>> runtime =
      model::MotionPriorRuntime::Load({.checkpoint = config.checkpoint, .body_model = config.body_model});
  if (runtime.ok()) {
    LoadSequencePrior(config.sequence_prior, runtime->get());
    const model::CheckpointMetadata& meta = (*runtime)->metadata();
    spdlog::info("model {} loaded in {:.2f} s (m={}, D={}, body {}); health SERVING", meta.model_version,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - load_start).count(),
                 meta.options.num_primitives, meta.options.latent_dim, (*runtime)->body_model().name());
    server->SetModel(std::shared_ptr<const model::MotionPriorRuntime>(std::move(*runtime)));
  } else {
    server->Shutdown(0);
  }
  server->Wait();
  // The signal thread may still be waiting: wake it with the private signal.
  pthread_kill(signal_thread.native_handle(), SIGUSR2);
  signal_thread.join();
  spdlog::info("server stopped");
  return runtime.ok() ? absl::OkStatus() : runtime.status();
}

}  // namespace motionprior::server
