// File: fuzz_input_file.h
//
// For fuzz targets whose parser reads a path: the input written to a file of
// this process (in /dev/shm when there is one, so no disk is touched), with
// the extension that picks the format.
#ifndef MOTIONPRIOR_FUZZ_FUZZ_INPUT_FILE_H_
#define MOTIONPRIOR_FUZZ_FUZZ_INPUT_FILE_H_

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

namespace motionprior::fuzz {

inline std::string WriteInputFile(const uint8_t* data, size_t size, const std::string& extension) {
  static const std::string folder = [] {
    const std::filesystem::path base = std::filesystem::exists("/dev/shm") ? "/dev/shm" : "/tmp";
    const std::filesystem::path dir = base / ("motionprior_fuzz_" + std::to_string(getpid()));
    std::filesystem::create_directories(dir);
    return dir.string();
  }();
  const std::string path = folder + "/input" + extension;
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    if (size > 0) std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  return path;
}

}  // namespace motionprior::fuzz

#endif  // MOTIONPRIOR_FUZZ_FUZZ_INPUT_FILE_H_
