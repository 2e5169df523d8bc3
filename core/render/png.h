// File: png.h
//
// A minimal PNG writer (8-bit RGB, no interlace, one IDAT chunk compressed
// by zlib): enough for the project's documentation pictures without an image
// library.
#ifndef MOTIONPRIOR_CORE_RENDER_PNG_H_
#define MOTIONPRIOR_CORE_RENDER_PNG_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace motionprior::render {

struct Image {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgb;  // row-major, top row first, 3 bytes per pixel.
};

// The PNG file bytes of `image`. InvalidArgument for an empty or inconsistent image.
absl::StatusOr<std::string> EncodePng(const Image& image);
absl::Status WritePng(const std::string& path, const Image& image);

}  // namespace motionprior::render

#endif  // MOTIONPRIOR_CORE_RENDER_PNG_H_
