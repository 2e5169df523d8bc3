// motionprior-server: serves a trained motion prior over gRPC
// (motionprior.v1.MotionPrior, motionprior.v1.MotionCompletion jobs kept in
// a SQLite store, grpc.health.v1, reflection).
//
//   motionprior-server                                   # models/prior.ckpt + models/open_body.npz on 127.0.0.1:50051
//   motionprior-server --config server.json --address 0.0.0.0:50051 --tls-cert server.pem --tls-key server.key
//   motionprior-server --job-store /var/lib/motionprior/jobs.sqlite --completion-workers 1
//
// Flags override the config file, which overrides the defaults.
// Exit codes: 0 clean shutdown, 1 could not load or serve, 2 bad flags/config.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <memory>
#include <thread>

#include "core/util/process_setup.h"
#include "server/server.h"
#include "server/server_config.h"
#include "tools/support/program.h"

namespace program = motionprior::program;
constexpr char kProgram[] = "motionprior-server";

int main(int argc, char** argv) {
  // Passive OpenMP waits and the malloc settings; torch threads are set per
  // worker by the WorkLimiter once the config is known.
  motionprior::ConfigureProcess(argc, argv, 0, motionprior::WorkerWait::kPassive, motionprior::MemoryUse::kReturn);
  namespace ms = motionprior::server;
  CLI::App app("motionprior-server: the motion-prior gRPC service");
  std::string config_path;
  ms::ServerConfig flags;
  app.add_option("--config", config_path, "JSON config file (keys as the flags; limits in an object \"limits\")");
  auto* address = app.add_option("--address", flags.address, "host:port to listen on (port 0: any free port)");
  auto* tls_cert = app.add_option("--tls-cert", flags.tls.cert_file, "TLS: the server's certificate chain (PEM)");
  auto* tls_key = app.add_option("--tls-key", flags.tls.key_file, "TLS: its private key (PEM)");
  auto* tls_client_ca = app.add_option("--tls-client-ca", flags.tls.client_ca_file,
                                       "mutual TLS: clients must present a certificate from this CA (PEM)");
  auto* insecure = app.add_flag("--allow-insecure", flags.allow_insecure,
                                "serve plaintext on an address other machines can reach (refused without it)");
  auto* tokens = app.add_option("--token-file", flags.token_file,
                                "bearer tokens (lines \"sha256:<hex> <principal> <scopes>\"; re-read on SIGHUP)");
  auto* metrics = app.add_option("--metrics-address", flags.metrics_address,
                                 "host:port serving Prometheus metrics at HTTP GET /metrics (\"\" = none)");
  auto* checkpoint = app.add_option("--checkpoint", flags.checkpoint, "trained prior (.ckpt)");
  auto* body = app.add_option("--body-model", flags.body_model, "body model .npz the prior was trained with");
  auto* sequence = app.add_option("--sequence-prior", flags.sequence_prior,
                                  "learned sequence prior for Sample (.ckpt; \"\" = N(0, I) only)");
  auto* workers = app.add_option("--workers", flags.workers, "requests running tensor work at once (0: one per core)");
  auto* threads =
      app.add_option("--torch-threads", flags.torch_threads, "libtorch threads per request (0: cores / workers)");
  auto* large = app.add_option("--large-workers", flags.large_workers,
                               "workers large calls may hold at once (0: workers - 1, at least 1)");
  auto* grace = app.add_option("--shutdown-grace-s", flags.shutdown_grace_s, "seconds running calls get on SIGTERM");
  auto* level = app.add_option("--log-level", flags.log_level, "trace, debug, info, warn, error, off");
  auto* max_frames = app.add_option("--max-frames", flags.limits.max_frames, "frames per Encode request");
  auto* max_ts = app.add_option("--max-timestamps", flags.limits.max_timestamps, "timestamps per Decode request");
  auto* max_vertices = app.add_option("--max-vertices", flags.limits.max_vertices, "frames x vertices per response");
  auto* max_bytes = app.add_option("--max-message-bytes", flags.limits.max_message_bytes, "bytes per message");
  auto* refine = app.add_option("--encode-refine-iterations", flags.limits.default_refine_iterations,
                                "refinement steps of an Encode request that asks for none (semi-amortized encoding)");
  ms::CompletionConfig& c = flags.completion;
  auto* store = app.add_option("--job-store", c.store,
                               std::string("completion jobs: an SQLite file (default ") + ms::kDefaultJobStore +
                                   ") or a PostgreSQL URL shared by replicas (postgresql://user@host/db)");
  auto* encoder = app.add_option("--init-encoder", c.init_encoder, "completion initialization encoder (.ckpt)");
  auto* job_workers = app.add_option("--completion-workers", c.workers, "completion jobs run at once");
  auto* job_threads = app.add_option("--completion-torch-threads", c.torch_threads, "libtorch threads per job");
  auto* queue = app.add_option("--completion-queue", c.queue_capacity, "completion jobs that may wait");
  auto* retention = app.add_option("--retention-s", c.retention_s, "seconds finished jobs are kept");
  auto* lease = app.add_option("--lease-s", c.lease_s,
                               "PostgreSQL job stores: seconds a replica's claim on a running job lasts unrenewed");
  if (std::optional<int> exit = program::ParseCommandLine(app, argc, argv)) return *exit;

  ms::ServerConfig config;
  config.completion.store = ms::kDefaultJobStore;  // Durable unless the file or a flag says otherwise.
  if (!config_path.empty()) {
    if (absl::Status s = ms::LoadServerConfigFile(config_path, &config); !s.ok()) {
      return program::Fail(kProgram, s);
    }
  }
  // Only the flags given on the command line override the file.
  if (*address) config.address = flags.address;
  if (*tls_cert) config.tls.cert_file = flags.tls.cert_file;
  if (*tls_key) config.tls.key_file = flags.tls.key_file;
  if (*tls_client_ca) config.tls.client_ca_file = flags.tls.client_ca_file;
  if (*insecure) config.allow_insecure = flags.allow_insecure;
  if (*tokens) config.token_file = flags.token_file;
  if (*metrics) config.metrics_address = flags.metrics_address;
  if (*checkpoint) config.checkpoint = flags.checkpoint;
  if (*body) config.body_model = flags.body_model;
  if (*sequence) config.sequence_prior = flags.sequence_prior;
  if (*workers) config.workers = flags.workers;
  if (*threads) config.torch_threads = flags.torch_threads;
  if (*large) config.large_workers = flags.large_workers;
  if (*grace) config.shutdown_grace_s = flags.shutdown_grace_s;
  if (*level) config.log_level = flags.log_level;
  if (*max_frames) config.limits.max_frames = flags.limits.max_frames;
  if (*max_ts) config.limits.max_timestamps = flags.limits.max_timestamps;
  if (*max_vertices) config.limits.max_vertices = flags.limits.max_vertices;
  if (*max_bytes) config.limits.max_message_bytes = flags.limits.max_message_bytes;
  if (*refine) config.limits.default_refine_iterations = flags.limits.default_refine_iterations;
  if (*store) config.completion.store = c.store;
  if (*encoder) config.completion.init_encoder = c.init_encoder;
  if (*job_workers) config.completion.workers = c.workers;
  if (*job_threads) config.completion.torch_threads = c.torch_threads;
  if (*queue) config.completion.queue_capacity = c.queue_capacity;
  if (*retention) config.completion.retention_s = c.retention_s;
  if (*lease) config.completion.lease_s = c.lease_s;
  if (absl::Status s = config.Validate(); !s.ok()) return program::Fail(kProgram, s);
  // Logs go to stderr, as documented (spdlog's default logger writes to
  // stdout); stdout stays free for what a supervisor pipes elsewhere.
  spdlog::set_default_logger(
      std::make_shared<spdlog::logger>("", std::make_shared<spdlog::sinks::stderr_color_sink_mt>()));
  spdlog::set_level(spdlog::level::from_str(config.log_level));
  if (absl::Status s = ms::RunServer(config); !s.ok()) {
    spdlog::error("{}", std::string(s.message()));
    return program::ExitCodeFor(s);
  }
  return 0;
}
