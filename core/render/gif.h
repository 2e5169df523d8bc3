// File: gif.h
//
// A minimal animated GIF writer (GIF89a, looping), for motions people would
// rather watch than read, without an image library or ffmpeg: one 256-colour
// palette for all frames, chosen from the frames' own colours (the most
// frequent of a 5-bit-per-channel histogram, so the body's shades survive),
// each pixel its nearest palette colour, LZW-coded.
#ifndef MOTIONPRIOR_CORE_RENDER_GIF_H_
#define MOTIONPRIOR_CORE_RENDER_GIF_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/render/png.h"

namespace motionprior::render {

// The GIF file bytes of `frames` (all the same size), each shown for
// `delay_centiseconds` (GIF's unit; 2-6553). InvalidArgument for no frames,
// frames of different sizes or a delay out of range.
absl::StatusOr<std::string> EncodeAnimatedGif(const std::vector<Image>& frames, int delay_centiseconds);
absl::Status WriteAnimatedGif(const std::string& path, const std::vector<Image>& frames, int delay_centiseconds);

}  // namespace motionprior::render

#endif  // MOTIONPRIOR_CORE_RENDER_GIF_H_
