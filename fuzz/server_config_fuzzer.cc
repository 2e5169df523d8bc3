// The server's JSON config (server/server_config.h), then its validation.
#include <cstddef>
#include <cstdint>
#include <string>

#include "server/server_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  motionprior::server::ServerConfig config;
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (motionprior::server::ApplyServerConfigJson(text, "fuzz.json", &config).ok()) (void)config.Validate();
  return 0;
}
