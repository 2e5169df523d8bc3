// BVH text (core/motion/bvh_import.h).
#include <cstddef>
#include <cstdint>

#include "absl/strings/string_view.h"
#include "core/motion/bvh_import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)motionprior::motion::ParseBvh(absl::string_view(reinterpret_cast<const char*>(data), size), "fuzz.bvh");
  return 0;
}
