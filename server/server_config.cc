#include "server/server_config.h"

#include <cmath>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"

namespace motionprior::server {
namespace {

absl::Status Positive(double value, const char* field) {
  if (!(value > 0)) return absl::InvalidArgumentError(absl::StrCat(field, ": must be > 0, got ", value));
  return absl::OkStatus();
}

template <typename T>
absl::Status Read(const nlohmann::json& object, const char* key, const std::string& where, T* out) {
  auto it = object.find(key);
  if (it == object.end()) return absl::OkStatus();
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    // nlohmann converts any number to an integer type, and one out of its
    // range is undefined behaviour (fuzz/server_config_fuzzer found 4.4e129
    // for max_timestamps): whole numbers within T's range only.
    if (it->is_number()) {
      const double value = it->get<double>();
      const bool whole = it->is_number_integer() || (std::isfinite(value) && std::floor(value) == value);
      const bool fits = it->is_number_unsigned()
                            ? it->get<uint64_t>() <= static_cast<uint64_t>(std::numeric_limits<T>::max())
                            : value >= static_cast<double>(std::numeric_limits<T>::min()) &&
                                  value <= static_cast<double>(std::numeric_limits<T>::max());
      if (!whole || !fits) {
        return absl::InvalidArgumentError(absl::StrCat(where, ": key \"", key, "\": must be a whole number in [",
                                                       std::numeric_limits<T>::min(), ", ",
                                                       std::numeric_limits<T>::max(), "], got ", it->dump()));
      }
    }
  }
  try {
    *out = it->get<T>();
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(where, ": key \"", key, "\": ", e.what()));
  }
  return absl::OkStatus();
}

absl::Status RejectUnknown(const nlohmann::json& object, std::initializer_list<const char*> known,
                           const std::string& where) {
  for (auto it = object.begin(); it != object.end(); ++it) {
    if (std::none_of(known.begin(), known.end(), [&](const char* k) { return it.key() == k; })) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": unknown key \"", it.key(), "\""));
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status ServiceLimits::Validate() const {
  MP_RETURN_IF_ERROR(Positive(max_frames, "limits.max_frames"));
  MP_RETURN_IF_ERROR(Positive(max_timestamps, "limits.max_timestamps"));
  MP_RETURN_IF_ERROR(Positive(max_vertices, "limits.max_vertices"));
  MP_RETURN_IF_ERROR(Positive(max_sample_count, "limits.max_sample_count"));
  MP_RETURN_IF_ERROR(Positive(max_duration_s, "limits.max_duration_s"));
  if (max_refine_iterations < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("limits.max_refine_iterations: must be >= 0, got ", max_refine_iterations));
  }
  if (!(max_refine_milliseconds >= 0) || !std::isfinite(max_refine_milliseconds)) {
    return absl::InvalidArgumentError(
        absl::StrCat("limits.max_refine_milliseconds: must be >= 0, got ", max_refine_milliseconds));
  }
  if (default_refine_iterations < 0 || default_refine_iterations > max_refine_iterations) {
    return absl::InvalidArgumentError(absl::StrCat("limits.default_refine_iterations: must be in [0, ",
                                                   max_refine_iterations, "], got ", default_refine_iterations));
  }
  if (max_message_bytes < 1024 || max_message_bytes > (int64_t{1} << 31) - 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("limits.max_message_bytes: must be in [1024, 2^31 - 1], got ", max_message_bytes));
  }
  // The advertised limit must work (100,000 once stopped at 66,841 frames).
  if (max_timestamps > max_message_bytes / kPoseAndJointsBytesPerFrame) {
    return absl::InvalidArgumentError(absl::StrCat(
        "limits.max_timestamps: ", max_timestamps, " decoded frames with joints take up to ",
        static_cast<double>(max_timestamps) * kPoseAndJointsBytesPerFrame,  // double: no overflow
        " bytes, over limits.max_message_bytes = ", max_message_bytes,
        " (at most ", max_message_bytes / kPoseAndJointsBytesPerFrame, " frames fit)"));
  }
  return absl::OkStatus();
}

absl::Status CompletionConfig::Validate() const {
  MP_RETURN_IF_ERROR(Positive(workers, "completion.workers"));
  MP_RETURN_IF_ERROR(Positive(torch_threads, "completion.torch_threads"));
  if (nice < 0 || nice > 19) return absl::InvalidArgumentError(absl::StrCat("completion.nice: must be in [0, 19], got ", nice));
  MP_RETURN_IF_ERROR(Positive(queue_capacity, "completion.queue_capacity"));
  MP_RETURN_IF_ERROR(Positive(retention_s, "completion.retention_s"));
  MP_RETURN_IF_ERROR(Positive(max_attempts, "completion.max_attempts"));
  MP_RETURN_IF_ERROR(Positive(store_retry_s, "completion.store_retry_s"));
  MP_RETURN_IF_ERROR(Positive(lease_s, "completion.lease_s"));
  MP_RETURN_IF_ERROR(Positive(default_iterations, "completion.default_iterations"));
  MP_RETURN_IF_ERROR(Positive(max_frames, "completion.max_frames"));
  MP_RETURN_IF_ERROR(Positive(max_points_per_frame, "completion.max_points_per_frame"));
  MP_RETURN_IF_ERROR(Positive(max_total_points, "completion.max_total_points"));
  MP_RETURN_IF_ERROR(Positive(max_duration_s, "completion.max_duration_s"));
  MP_RETURN_IF_ERROR(Positive(max_iterations, "completion.max_iterations"));
  if (default_repair_passes < 0 || default_repair_passes > kMaxRepairPasses) {
    return absl::InvalidArgumentError(absl::StrCat("completion.default_repair_passes: must be in [0, ",
                                                   kMaxRepairPasses, "], got ", default_repair_passes));
  }
  if (default_iterations > max_iterations) {
    return absl::InvalidArgumentError(absl::StrCat("completion.default_iterations: ", default_iterations,
                                                   " exceeds completion.max_iterations ", max_iterations));
  }
  return absl::OkStatus();
}

absl::Status TlsConfig::Validate() const {
  if (cert_file.empty() != key_file.empty()) {
    return absl::InvalidArgumentError(
        "tls: cert_file and key_file go together (the certificate chain and its private key, PEM)");
  }
  if (!client_ca_file.empty() && cert_file.empty()) {
    return absl::InvalidArgumentError("tls.client_ca_file: mutual TLS needs the server's cert_file and key_file too");
  }
  return absl::OkStatus();
}

bool IsLoopbackAddress(const std::string& address) {
  if (absl::StartsWith(address, "unix:") || absl::StartsWith(address, "unix-abstract:")) return true;
  std::string host = address;
  for (const char* scheme : {"ipv4:", "ipv6:"}) {
    if (absl::StartsWith(host, scheme)) host = host.substr(std::strlen(scheme));
  }
  if (absl::StartsWith(host, "[")) {
    host = host.substr(1, host.find(']') == std::string::npos ? std::string::npos : host.find(']') - 1);
  } else if (const size_t colon = host.rfind(':'); colon != std::string::npos) {
    host = host.substr(0, colon);
  }
  return host == "localhost" || host == "::1" || absl::StartsWith(host, "127.");
}

absl::Status ServerConfig::Validate() const {
  if (address.empty()) return absl::InvalidArgumentError("address: must be host:port");
  MP_RETURN_IF_ERROR(tls.Validate());
  if (!tls.enabled() && !allow_insecure && !IsLoopbackAddress(address)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "address ", address, " is reachable from other machines: give tls.cert_file and tls.key_file (--tls-cert, "
        "--tls-key), or allow_insecure (--allow-insecure) to serve plaintext there anyway"));
  }
  if (!metrics_address.empty() && !allow_insecure && !IsLoopbackAddress(metrics_address)) {
    // The metrics page is plain HTTP with no auth: it stays on this machine
    // unless the operator says otherwise (a pod's scrape port, say).
    return absl::InvalidArgumentError(absl::StrCat("metrics_address ", metrics_address,
                                                   " is reachable from other machines and served as plain HTTP: use a "
                                                   "loopback address, or allow_insecure (--allow-insecure)"));
  }
  if (checkpoint.empty()) return absl::InvalidArgumentError("checkpoint: must name a .ckpt file");
  if (body_model.empty()) return absl::InvalidArgumentError("body_model: must name a body model .npz");
  if (workers < 0) return absl::InvalidArgumentError(absl::StrCat("workers: must be >= 0, got ", workers));
  if (torch_threads < 0) {
    return absl::InvalidArgumentError(absl::StrCat("torch_threads: must be >= 0, got ", torch_threads));
  }
  if (large_workers < 0 || (workers > 0 && large_workers > workers)) {
    return absl::InvalidArgumentError(
        absl::StrCat("large_workers: must be in [0, workers = ", workers, "], got ", large_workers));
  }
  if (!(shutdown_grace_s >= 0)) return absl::InvalidArgumentError("shutdown_grace_s: must be >= 0");
  MP_RETURN_IF_ERROR(Positive(keepalive_time_ms, "keepalive_time_ms"));
  MP_RETURN_IF_ERROR(Positive(keepalive_timeout_ms, "keepalive_timeout_ms"));
  MP_RETURN_IF_ERROR(completion.Validate());
  return limits.Validate();
}

int ServerConfig::ResolvedWorkers(int cores) const { return workers > 0 ? workers : std::max(1, cores); }

int ServerConfig::ResolvedTorchThreads(int cores) const {
  return torch_threads > 0 ? torch_threads : std::max(1, cores / ResolvedWorkers(cores));
}

absl::Status ApplyServerConfigJson(const std::string& json_text, const std::string& source, ServerConfig* config) {
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(json_text);
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(source, ": not valid JSON: ", e.what()));
  }
  if (!root.is_object()) return absl::InvalidArgumentError(absl::StrCat(source, ": expected a JSON object"));
  MP_RETURN_IF_ERROR(RejectUnknown(root,
                                   {"address", "tls", "allow_insecure", "token_file", "metrics_address", "checkpoint",
                                    "body_model", "sequence_prior", "workers", "torch_threads", "large_workers",
                                    "shutdown_grace_s", "keepalive_time_ms", "keepalive_timeout_ms", "log_level",
                                    "limits", "completion"},
                                   source));
  MP_RETURN_IF_ERROR(Read(root, "address", source, &config->address));
  MP_RETURN_IF_ERROR(Read(root, "allow_insecure", source, &config->allow_insecure));
  MP_RETURN_IF_ERROR(Read(root, "token_file", source, &config->token_file));
  MP_RETURN_IF_ERROR(Read(root, "metrics_address", source, &config->metrics_address));
  if (auto it = root.find("tls"); it != root.end()) {
    const std::string where = source + ": tls";
    if (!it->is_object()) return absl::InvalidArgumentError(absl::StrCat(where, ": expected an object"));
    MP_RETURN_IF_ERROR(RejectUnknown(*it, {"cert_file", "key_file", "client_ca_file"}, where));
    MP_RETURN_IF_ERROR(Read(*it, "cert_file", where, &config->tls.cert_file));
    MP_RETURN_IF_ERROR(Read(*it, "key_file", where, &config->tls.key_file));
    MP_RETURN_IF_ERROR(Read(*it, "client_ca_file", where, &config->tls.client_ca_file));
  }
  MP_RETURN_IF_ERROR(Read(root, "checkpoint", source, &config->checkpoint));
  MP_RETURN_IF_ERROR(Read(root, "body_model", source, &config->body_model));
  MP_RETURN_IF_ERROR(Read(root, "sequence_prior", source, &config->sequence_prior));
  MP_RETURN_IF_ERROR(Read(root, "workers", source, &config->workers));
  MP_RETURN_IF_ERROR(Read(root, "torch_threads", source, &config->torch_threads));
  MP_RETURN_IF_ERROR(Read(root, "large_workers", source, &config->large_workers));
  MP_RETURN_IF_ERROR(Read(root, "shutdown_grace_s", source, &config->shutdown_grace_s));
  MP_RETURN_IF_ERROR(Read(root, "keepalive_time_ms", source, &config->keepalive_time_ms));
  MP_RETURN_IF_ERROR(Read(root, "keepalive_timeout_ms", source, &config->keepalive_timeout_ms));
  MP_RETURN_IF_ERROR(Read(root, "log_level", source, &config->log_level));
  if (auto it = root.find("limits"); it != root.end()) {
    const std::string where = source + ": limits";
    if (!it->is_object()) return absl::InvalidArgumentError(absl::StrCat(where, ": expected an object"));
    MP_RETURN_IF_ERROR(RejectUnknown(*it,
                                     {"max_frames", "max_timestamps", "max_vertices", "max_message_bytes",
                                      "max_sample_count", "max_duration_s", "max_refine_iterations",
                                      "max_refine_milliseconds", "default_refine_iterations"},
                                     where));
    ServiceLimits& l = config->limits;
    MP_RETURN_IF_ERROR(Read(*it, "max_frames", where, &l.max_frames));
    MP_RETURN_IF_ERROR(Read(*it, "max_timestamps", where, &l.max_timestamps));
    MP_RETURN_IF_ERROR(Read(*it, "max_vertices", where, &l.max_vertices));
    MP_RETURN_IF_ERROR(Read(*it, "max_message_bytes", where, &l.max_message_bytes));
    MP_RETURN_IF_ERROR(Read(*it, "max_sample_count", where, &l.max_sample_count));
    MP_RETURN_IF_ERROR(Read(*it, "max_duration_s", where, &l.max_duration_s));
    MP_RETURN_IF_ERROR(Read(*it, "max_refine_iterations", where, &l.max_refine_iterations));
    MP_RETURN_IF_ERROR(Read(*it, "max_refine_milliseconds", where, &l.max_refine_milliseconds));
    MP_RETURN_IF_ERROR(Read(*it, "default_refine_iterations", where, &l.default_refine_iterations));
  }
  if (auto it = root.find("completion"); it != root.end()) {
    const std::string where = source + ": completion";
    if (!it->is_object()) return absl::InvalidArgumentError(absl::StrCat(where, ": expected an object"));
    MP_RETURN_IF_ERROR(RejectUnknown(*it,
                                     {"init_encoder", "store", "workers", "torch_threads", "nice", "queue_capacity",
                                      "retention_s", "max_attempts", "store_retry_s", "lease_s", "default_iterations",
                                      "default_per_frame_start", "default_repair_passes", "max_frames", "max_points_per_frame",
                                      "max_total_points", "max_duration_s", "max_iterations"},
                                     where));
    CompletionConfig& c = config->completion;
    MP_RETURN_IF_ERROR(Read(*it, "init_encoder", where, &c.init_encoder));
    MP_RETURN_IF_ERROR(Read(*it, "store", where, &c.store));
    MP_RETURN_IF_ERROR(Read(*it, "workers", where, &c.workers));
    MP_RETURN_IF_ERROR(Read(*it, "torch_threads", where, &c.torch_threads));
    MP_RETURN_IF_ERROR(Read(*it, "nice", where, &c.nice));
    MP_RETURN_IF_ERROR(Read(*it, "queue_capacity", where, &c.queue_capacity));
    MP_RETURN_IF_ERROR(Read(*it, "retention_s", where, &c.retention_s));
    MP_RETURN_IF_ERROR(Read(*it, "max_attempts", where, &c.max_attempts));
    MP_RETURN_IF_ERROR(Read(*it, "store_retry_s", where, &c.store_retry_s));
    MP_RETURN_IF_ERROR(Read(*it, "lease_s", where, &c.lease_s));
    MP_RETURN_IF_ERROR(Read(*it, "default_iterations", where, &c.default_iterations));
    MP_RETURN_IF_ERROR(Read(*it, "default_per_frame_start", where, &c.default_per_frame_start));
    MP_RETURN_IF_ERROR(Read(*it, "default_repair_passes", where, &c.default_repair_passes));
    MP_RETURN_IF_ERROR(Read(*it, "max_frames", where, &c.max_frames));
    MP_RETURN_IF_ERROR(Read(*it, "max_points_per_frame", where, &c.max_points_per_frame));
    MP_RETURN_IF_ERROR(Read(*it, "max_total_points", where, &c.max_total_points));
    MP_RETURN_IF_ERROR(Read(*it, "max_duration_s", where, &c.max_duration_s));
    MP_RETURN_IF_ERROR(Read(*it, "max_iterations", where, &c.max_iterations));
  }
  return absl::OkStatus();
}

absl::Status LoadServerConfigFile(const std::string& path, ServerConfig* config) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open the config file"));
  std::stringstream text;
  text << in.rdbuf();
  return ApplyServerConfigJson(text.str(), path, config);
}

}  // namespace motionprior::server
