#include "server/token_auth.h"

#include <openssl/crypto.h>
#include <openssl/sha.h>

#include <algorithm>
#include <fstream>
#include <iterator>
#include <sstream>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace motionprior::server {
namespace {

constexpr absl::string_view kDigestPrefix = "sha256:";
constexpr absl::string_view kBearerPrefix = "Bearer ";

std::array<uint8_t, 32> Sha256(absl::string_view text) {
  std::array<uint8_t, 32> digest{};
  SHA256(reinterpret_cast<const unsigned char*>(text.data()), text.size(), digest.data());
  return digest;
}

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool ParseDigest(absl::string_view hex, std::array<uint8_t, 32>* digest) {
  if (hex.size() != 64) return false;
  for (size_t i = 0; i < 32; ++i) {
    const int high = HexValue(hex[2 * i]);
    const int low = HexValue(hex[2 * i + 1]);
    if (high < 0 || low < 0) return false;
    (*digest)[i] = static_cast<uint8_t>(high * 16 + low);
  }
  return true;
}

constexpr Scope kScopes[] = {Scope::kRead, Scope::kSubmit, Scope::kAdmin};

// The names are ScopeName's: one spelling for the file and the messages.
absl::StatusOr<uint32_t> ParseScopes(absl::string_view text) {
  uint32_t scopes = 0;
  for (absl::string_view name : absl::StrSplit(text, ',')) {
    const Scope* scope = std::find_if(std::begin(kScopes), std::end(kScopes),
                                      [name](Scope s) { return name == ScopeName(s); });
    if (scope == std::end(kScopes)) {
      return absl::InvalidArgumentError(absl::StrCat("unknown scope \"", name, "\" (read, submit, admin)"));
    }
    scopes |= static_cast<uint32_t>(*scope);
  }
  return scopes;
}

constexpr uint32_t kAllScopes = static_cast<uint32_t>(Scope::kRead) | static_cast<uint32_t>(Scope::kSubmit) |
                                static_cast<uint32_t>(Scope::kAdmin);

}  // namespace

const char* ScopeName(Scope scope) {
  switch (scope) {
    case Scope::kRead:
      return "read";
    case Scope::kSubmit:
      return "submit";
    case Scope::kAdmin:
      return "admin";
  }
  return "?";
}

absl::StatusOr<std::vector<TokenEntry>> ParseTokenFile(absl::string_view text, const std::string& path) {
  std::vector<TokenEntry> entries;
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line.front() == '#') continue;
    const std::vector<absl::string_view> fields = absl::StrSplit(line, absl::ByAnyChar(" \t"), absl::SkipEmpty());
    auto error = [&](absl::string_view what) {
      return absl::InvalidArgumentError(absl::StrCat(path, ":", line_number, ": ", what,
                                                     " (expected: sha256:<64 hex digits> <principal> <scopes>)"));
    };
    if (fields.size() != 3) return error(absl::StrCat(fields.size(), " fields"));
    TokenEntry entry;
    absl::string_view digest = fields[0];
    if (!absl::ConsumePrefix(&digest, kDigestPrefix) || !ParseDigest(digest, &entry.digest)) {
      return error("the first field is not a SHA-256 digest");
    }
    entry.principal.name = std::string(fields[1]);
    absl::StatusOr<uint32_t> scopes = ParseScopes(fields[2]);
    if (!scopes.ok()) return error(scopes.status().message());
    entry.principal.scopes = *scopes;
    for (const TokenEntry& other : entries) {
      if (CRYPTO_memcmp(other.digest.data(), entry.digest.data(), entry.digest.size()) == 0) {
        return error("the same token is listed twice");
      }
    }
    entries.push_back(std::move(entry));
  }
  return entries;
}

absl::StatusOr<std::unique_ptr<TokenAuthenticator>> TokenAuthenticator::FromFile(const std::string& path) {
  if (path.empty()) return absl::InvalidArgumentError("token_file: empty path");
  std::unique_ptr<TokenAuthenticator> auth(new TokenAuthenticator(path));
  absl::StatusOr<size_t> loaded = auth->Reload();
  if (!loaded.ok()) return loaded.status();
  return auth;
}

absl::StatusOr<size_t> TokenAuthenticator::Reload() {
  std::ifstream file(path_, std::ios::binary);
  if (!file) return absl::NotFoundError(absl::StrCat(path_, ": cannot read the token file"));
  std::ostringstream text;
  text << file.rdbuf();
  absl::StatusOr<std::vector<TokenEntry>> parsed = ParseTokenFile(text.str(), path_);
  if (!parsed.ok()) return parsed.status();
  auto entries = std::make_shared<const std::vector<TokenEntry>>(std::move(*parsed));
  std::lock_guard<std::mutex> lock(mutex_);
  entries_ = std::move(entries);
  return entries_->size();
}

absl::StatusOr<Principal> TokenAuthenticator::Authorize(const grpc::ServerContext& context, Scope scope) const {
  if (!enabled()) return Principal{"", kAllScopes};
  const auto& metadata = context.client_metadata();
  auto it = metadata.find("authorization");
  if (it == metadata.end()) return Authorize(nullptr, scope);
  const std::string value(it->second.data(), it->second.size());
  return Authorize(&value, scope);
}

absl::StatusOr<Principal> TokenAuthenticator::Authorize(const std::string* authorization, Scope scope) const {
  if (!enabled()) return Principal{"", kAllScopes};
  if (authorization == nullptr) {
    return absl::UnauthenticatedError("no \"authorization: Bearer <token>\" metadata (this server requires a token)");
  }
  absl::string_view token = *authorization;
  if (!absl::ConsumePrefix(&token, kBearerPrefix) || token.empty()) {
    return absl::UnauthenticatedError("the authorization metadata is not \"Bearer <token>\"");
  }
  const std::array<uint8_t, 32> digest = Sha256(token);
  std::shared_ptr<const std::vector<TokenEntry>> entries;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    entries = entries_;
  }
  // Every entry is compared, found or not: the time depends only on how many
  // tokens there are.
  const TokenEntry* match = nullptr;
  for (const TokenEntry& entry : *entries) {
    if (CRYPTO_memcmp(entry.digest.data(), digest.data(), digest.size()) == 0) match = &entry;
  }
  if (match == nullptr) return absl::UnauthenticatedError("the token is not valid (unknown or revoked)");
  if (!match->principal.Has(scope)) {
    return absl::PermissionDeniedError(
        absl::StrCat("the token of \"", match->principal.name, "\" lacks the \"", ScopeName(scope), "\" scope"));
  }
  return match->principal;
}

}  // namespace motionprior::server
