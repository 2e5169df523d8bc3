// One frame's point-cloud file (core/io/point_cloud_files.h): the first
// byte picks .ply or .xyz.
#include <cstddef>
#include <cstdint>

#include "core/io/point_cloud_files.h"
#include "fuzz/fuzz_input_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const bool ply = data[0] & 1;
  const std::string path = motionprior::fuzz::WriteInputFile(data + 1, size - 1, ply ? ".ply" : ".xyz");
  if (ply) {
    (void)motionprior::io::ReadPlyPoints(path);
  } else {
    (void)motionprior::io::ReadXyzPoints(path);
  }
  return 0;
}
