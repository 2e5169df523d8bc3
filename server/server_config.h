// File: server_config.h
//
// ServerConfig: everything motionprior-server can be told, with defaults that
// serve the shipped model on loopback. Read from a JSON file (keys = field
// names, unknown keys rejected so typos do not go unnoticed) and then
// overridden by command-line flags:
//
//   {"address": "0.0.0.0:50051", "checkpoint": "models/prior.ckpt",
//    "limits": {"max_frames": 20000}, "workers": 2,
//    "completion": {"store": "/var/lib/motionprior/jobs.sqlite", "workers": 1}}
#ifndef MOTIONPRIOR_SERVER_SERVER_CONFIG_H_
#define MOTIONPRIOR_SERVER_SERVER_CONFIG_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace motionprior::server {

// Request limits (reported by GetModelInfo). Exceeding one is
// RESOURCE_EXHAUSTED naming the field.

// Most bytes one decoded frame takes in a response with poses and joint
// positions: rotations (at most 9 numbers x 20 joints), translation and 22
// joints as float32, the timestamp as a double (convert.cc checks the same).
inline constexpr int64_t kPoseAndJointsBytesPerFrame = 4 * (9 * 20 + 3) + 8 + 4 * 3 * 22;

struct ServiceLimits {
  // Frames in one Encode request (the encoder is quadratic in T).
  int64_t max_frames = 10000;
  // Timestamps in one Decode request, and frames per decoded Sample. Every
  // Decode within it fits a response of max_message_bytes with poses and
  // joints in any rotation format (Validate checks it); BVH text and mesh
  // vertices are bounded by the message size (RESOURCE_EXHAUSTED naming it).
  int64_t max_timestamps = 60000;
  // Frames x V vertex positions in one response (12 bytes each).
  int64_t max_vertices = 4000000;
  // Bytes in one request or response message (gRPC's own limit is set to it).
  int64_t max_message_bytes = 64 << 20;
  // Motions in one Sample request.
  int64_t max_sample_count = 64;
  // Longest clip Sample or Decode accepts (duration_s), seconds.
  double max_duration_s = 600.0;
  // Largest Encode refinement budgets (EncodeRefinement).
  int64_t max_refine_iterations = 1000;
  double max_refine_milliseconds = 10000.0;
  // Refinement steps of an Encode request that names none. 25 steps halve
  // the shipped prior's held-out MPJPE (88 -> 42 mm; 10 steps: 55 mm;
  // models/prior.md, diagnostic) for ~0.3 s of an idle core per 100-frame
  // motion, against ~6 ms for the encoder alone (docs/api.md); 0 gives the
  // encoder's latents.
  int64_t default_refine_iterations = 25;

  absl::Status Validate() const;
};

// motionprior-server's job store when neither the config file nor a flag
// names one (relative to the working directory; out/ is not versioned).
inline constexpr char kDefaultJobStore[] = "out/jobs.sqlite";

// The most segment repairs a job may ask for: each costs about one more full
// fit (CompletionOptions.repair_passes).
inline constexpr int64_t kMaxRepairPasses = 3;

// Completion jobs (the MotionCompletion service): per-job limits, the queue,
// the workers and the job store.
struct CompletionConfig {
  // The initialization encoder trained for the prior; when the file is
  // missing the server warns and completes with z_init = 0.
  std::string init_encoder = "models/completion_encoder.ckpt";
  // Where job records, inputs and results live (server/job_store.h): an
  // SQLite file ("out/jobs.sqlite" or "sqlite:out/jobs.sqlite"; its folder is
  // created; one server per file, a second one is refused), or a PostgreSQL
  // database that replicas share ("postgresql://user@host/db"). Empty: SQLite
  // in memory, nothing survives a restart (tests; motionprior-server's default
  // is kDefaultJobStore).
  std::string store;
  // PostgreSQL stores: seconds a replica's claim on a running job lasts
  // without renewal (renewed every lease_s / 5). A job whose replica died runs
  // again on another one this long after its last renewal.
  double lease_s = 10.0;
  // Jobs run at once, each on its own thread with `torch_threads` libtorch
  // threads, at niceness `nice` so that Encode / Decode (niceness 0) win the
  // cores when both want them.
  int workers = 1;
  int torch_threads = 1;
  int nice = 10;
  // Jobs that may wait; Complete beyond it answers RESOURCE_EXHAUSTED.
  int queue_capacity = 16;
  // Seconds a finished job (record, input, result) is kept.
  double retention_s = 7 * 24 * 3600.0;
  // Runs a job may start: one interrupted by a crash re-runs after the
  // restart until it has started this many times, then ends FAILED.
  int max_attempts = 2;
  // Seconds a run's result is retried while the store refuses it (a full
  // disk) before the job ends FAILED without it.
  double store_retry_s = 600.0;
  // Iterations of a job whose options do not say.
  int64_t default_iterations = 200;
  // Whether a job whose options do not say also fits from the per-frame
  // start (CompletionOptions.per_frame_start): lower error in every measured
  // cell for about twice the job's time (docs/completion.md).
  bool default_per_frame_start = true;
  // Segment repairs of a job whose options do not say (0..kMaxRepairPasses;
  // CompletionOptions.repair_passes): docs/completion.md, "Segment repair".
  int64_t default_repair_passes = 1;
  // Per-job limits (RESOURCE_EXHAUSTED naming the field beyond them).
  int64_t max_frames = 600;
  int64_t max_points_per_frame = 20000;
  int64_t max_total_points = 4000000;
  double max_duration_s = 60.0;
  int64_t max_iterations = 2000;

  absl::Status Validate() const;
};

// Transport security (docs/api.md, "TLS"). Plaintext when no certificate is
// given: fine on loopback, refused elsewhere unless allow_insecure.
struct TlsConfig {
  // PEM files: the server's certificate chain and its private key (both or
  // neither), and the CA whose certificates every client must present
  // (mutual TLS; empty: clients are not asked for one). Read at start: a
  // changed certificate takes a restart.
  std::string cert_file;
  std::string key_file;
  std::string client_ca_file;
  bool enabled() const { return !cert_file.empty() || !key_file.empty(); }
  absl::Status Validate() const;
};

// Whether `address` (host:port, ipv4:/ipv6: or unix: targets) can only be
// reached from this machine: 127.x.y.z, ::1, localhost, unix sockets.
bool IsLoopbackAddress(const std::string& address);

struct ServerConfig {
  // host:port to listen on; port 0 picks a free port (tests).
  std::string address = "127.0.0.1:50051";
  TlsConfig tls;
  // Serve plaintext on an address other machines can reach (a warning is
  // logged); without it the server refuses to start there without TLS.
  bool allow_insecure = false;
  // Bearer tokens (token_auth.h): every RPC but health needs one listed here.
  // "" = no token auth (the default, for loopback use). Re-read on SIGHUP.
  std::string token_file;
  // host:port of the Prometheus metrics endpoint (HTTP GET /metrics,
  // metrics_http.h); "" = none. Loopback unless allow_insecure, like address.
  std::string metrics_address;
  // The trained prior and the body model it was trained with.
  std::string checkpoint = "models/prior.ckpt";
  std::string body_model = "models/open_body.npz";
  // The learned sequence prior Sample draws from (trained for `checkpoint`);
  // missing or unusable: a warning, and Sample draws from N(0, I). "" = none.
  std::string sequence_prior = "models/sequence_prior.ckpt";
  // Requests doing tensor work at once (a semaphore; others queue, honouring
  // their deadline). 0: one per core.
  int workers = 0;
  // libtorch intra-op threads per request; workers x torch_threads should not
  // exceed the cores. 0: cores / workers (at least 1).
  int torch_threads = 0;
  // Of the workers, how many large calls (refining Encodes, continuations,
  // decodes of over 1,000 frames or with vertices) may hold at once, so that
  // small ones always find a slot (work_limiter.h). 0: workers - 1, at least 1.
  int large_workers = 0;
  // Seconds running requests get to finish on SIGTERM / SIGINT.
  double shutdown_grace_s = 5.0;
  // HTTP/2 keepalive ping period and timeout, milliseconds.
  int keepalive_time_ms = 60000;
  int keepalive_timeout_ms = 20000;
  // spdlog level: trace, debug, info, warn, error, off.
  std::string log_level = "info";
  ServiceLimits limits;
  CompletionConfig completion;

  absl::Status Validate() const;
  // workers / torch_threads with 0 resolved against `cores`.
  int ResolvedWorkers(int cores) const;
  int ResolvedTorchThreads(int cores) const;
};

// Overlays the keys present in the JSON text onto `config`.
absl::Status ApplyServerConfigJson(const std::string& json_text, const std::string& source, ServerConfig* config);
absl::Status LoadServerConfigFile(const std::string& path, ServerConfig* config);

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_SERVER_CONFIG_H_
