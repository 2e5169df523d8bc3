// .npy and .npz bytes (core/io): the first byte picks which.
#include <cstddef>
#include <cstdint>

#include "absl/strings/string_view.h"
#include "core/io/npy.h"
#include "core/io/npz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const absl::string_view bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (data[0] & 1) {
    (void)motionprior::io::ParseNpz(bytes, "fuzz.npz");
  } else {
    (void)motionprior::io::ParseNpy(bytes, "fuzz.npy");
  }
  return 0;
}
