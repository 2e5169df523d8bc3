// The CLI's motion and latents files (client/cli/motion_files.h): the first
// byte picks .json, .csv or .npz, and motion or latents.
#include <cstddef>
#include <cstdint>

#include "client/cli/motion_files.h"
#include "fuzz/fuzz_input_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  static const char* const kExtensions[] = {".json", ".csv", ".npz"};
  const char* extension = kExtensions[(data[0] & 0x7f) % 3];
  const std::string path = motionprior::fuzz::WriteInputFile(data + 1, size - 1, extension);
  if (data[0] & 0x80) {
    (void)motionprior::cli::ReadLatentsFile(path);
  } else {
    (void)motionprior::cli::ReadMotionFile(path);
  }
  return 0;
}
