// File: film_strip.h
//
// Film strips of motions, for looking rather than reading: `frames` evenly
// spaced times, a row per view (front, and side unless turned off) per
// motion, the rows of several motions at the same fractions of their
// durations (input above its reconstruction, completion above the truth).
// Tools only: the server links no renderer.
#ifndef MOTIONPRIOR_TOOLS_SUPPORT_FILM_STRIP_H_
#define MOTIONPRIOR_TOOLS_SUPPORT_FILM_STRIP_H_

#include <vector>

#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/motion/body_motion.h"
#include "core/render/png.h"

namespace motionprior::tools {

struct FilmStripOptions {
  int frames = 6;
  int tile_width = 240;  // pixels per body picture
  int tile_height = 360;
  bool side_view = true;  // a second row per motion, seen from its left
  absl::Status Validate() const;
};

absl::StatusOr<render::Image> RenderFilmStrip(const std::vector<const motion::BodyMotion*>& motions,
                                              const body::BodyModel& model, const FilmStripOptions& options = {});

}  // namespace motionprior::tools

#endif  // MOTIONPRIOR_TOOLS_SUPPORT_FILM_STRIP_H_
