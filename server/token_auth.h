// File: token_auth.h
//
// Bearer-token authentication and scopes (issue 15). Clients send
// `authorization: Bearer <token>` metadata; the server keeps only SHA-256
// digests of the tokens, in a token file, one per line:
//
//   # sha256:<64 hex digits of SHA-256(token)>  <principal>  <scope>[,<scope>...]
//   sha256:9f86d081884c7d659a2feaa0c55ad015a3bf4f1b2b0b822cd15d6c15b0f00a08  studio-a  read,submit
//
// (`printf %s "$TOKEN" | sha256sum` makes the digest.) Scopes:
//   read    Encode, Decode, Sample, GetModelInfo, GetCompletionInfo, reflection
//   submit  completion jobs: Complete, UploadPointClouds, and Get / List / Wait /
//           Watch / Cancel / GetJobResult of the principal's own jobs
//   admin   everything, every principal's jobs
// Health is answered without a token (probes and load balancers ask it).
//
// A presented token is hashed and compared with every digest in constant time
// (CRYPTO_memcmp, no early exit), so the answer's timing says nothing about
// how close a guess came. Reload() re-reads the file (the server calls it on
// SIGHUP): a removed line revokes its token for every later call; a file that
// no longer parses keeps the previous tokens and reports why.
//
// Without a token file the server is open, as before: every call is the
// anonymous principal "" with every scope (the default, for loopback use).
#ifndef MOTIONPRIOR_SERVER_TOKEN_AUTH_H_
#define MOTIONPRIOR_SERVER_TOKEN_AUTH_H_

#include <grpcpp/server_context.h>

#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace motionprior::server {

enum class Scope : uint32_t {
  kRead = 1u << 0,
  kSubmit = 1u << 1,
  kAdmin = 1u << 2,
};

const char* ScopeName(Scope scope);

struct Principal {
  // The token file's name for the caller ("" when auth is off); jobs record it
  // as their owner.
  std::string name;
  uint32_t scopes = 0;

  bool Has(Scope scope) const { return (scopes & static_cast<uint32_t>(scope)) != 0; }
  // Admins see every job; everyone else only their own.
  bool MaySee(absl::string_view owner) const { return Has(Scope::kAdmin) || owner == name; }
};

struct TokenEntry {
  std::array<uint8_t, 32> digest{};  // SHA-256 of the token
  Principal principal;
};

// Parses a token file's text; errors name `path` and the line.
absl::StatusOr<std::vector<TokenEntry>> ParseTokenFile(absl::string_view text, const std::string& path);

class TokenAuthenticator {
 public:
  // Auth off: every call is the anonymous principal with every scope.
  TokenAuthenticator() = default;
  // Reads `path` (a missing, unreadable or malformed file is an error).
  static absl::StatusOr<std::unique_ptr<TokenAuthenticator>> FromFile(const std::string& path);

  bool enabled() const { return !path_.empty(); }
  // Re-reads the token file; on error the current tokens stay. Returns the
  // number of tokens now accepted.
  absl::StatusOr<size_t> Reload();

  // The caller of `context`, which must hold `scope`: UNAUTHENTICATED without
  // a valid token, PERMISSION_DENIED naming the missing scope.
  absl::StatusOr<Principal> Authorize(const grpc::ServerContext& context, Scope scope) const;
  // The same for a raw `authorization` metadata value (nullptr: none sent).
  absl::StatusOr<Principal> Authorize(const std::string* authorization, Scope scope) const;

 private:
  explicit TokenAuthenticator(std::string path) : path_(std::move(path)) {}

  const std::string path_;
  mutable std::mutex mutex_;
  std::shared_ptr<const std::vector<TokenEntry>> entries_;  // Guarded by mutex_; swapped whole on Reload.
};

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_TOKEN_AUTH_H_
