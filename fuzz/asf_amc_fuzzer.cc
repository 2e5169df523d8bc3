// ASF skeleton and AMC motion text (core/motion/asf_amc_import.h): the input
// is the ASF, then a NUL byte, then the AMC read against it.
#include <cstddef>
#include <cstdint>

#include "absl/strings/string_view.h"
#include "core/motion/asf_amc_import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const absl::string_view input(reinterpret_cast<const char*>(data), size);
  const size_t split = input.find('\0');
  const absl::string_view asf = input.substr(0, split);
  auto skeleton = motionprior::motion::ParseAsf(asf, "fuzz.asf");
  if (skeleton.ok() && split != absl::string_view::npos) {
    (void)motionprior::motion::ParseAmc(input.substr(split + 1), *skeleton, "fuzz.amc");
  }
  return 0;
}
