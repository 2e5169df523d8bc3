// File: film_strip.h
//
// Film strips of motions, for looking rather than reading: `frames` evenly
// spaced times, a row per view (front, and side unless turned off) per
// motion, the rows of several motions at the same fractions of their
// durations (input above its reconstruction, completion above the truth, a
// capture file's skeleton above the body it was retargeted onto).
// Tools only: the server links no renderer.
#ifndef MOTIONPRIOR_TOOLS_SUPPORT_FILM_STRIP_H_
#define MOTIONPRIOR_TOOLS_SUPPORT_FILM_STRIP_H_

#include <vector>

#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/motion/body_motion.h"
#include "core/motion/retarget.h"
#include "core/render/png.h"
#include "core/render/stick_figure.h"

namespace motionprior::tools {

struct FilmStripOptions {
  int frames = 6;
  int tile_width = 240;  // pixels per body picture
  int tile_height = 360;
  bool side_view = true;  // a second row per motion, seen from its left
  absl::Status Validate() const;
};

// A skeleton's poses over time (metres, Y up, facing +Z like the body).
struct SkeletonTrack {
  std::vector<double> timestamps;           // seconds, increasing
  std::vector<render::StickFigure> frames;  // [timestamps]
};

// One row of a strip: a body motion skinned on the model, or a skeleton.
struct FilmStripRow {
  const motion::BodyMotion* body = nullptr;
  const SkeletonTrack* skeleton = nullptr;
};

// `model` skins the body rows (may be null when there are none).
absl::StatusOr<render::Image> RenderFilmStrip(const std::vector<FilmStripRow>& rows, const body::BodyModel* model,
                                              const FilmStripOptions& options = {});
absl::StatusOr<render::Image> RenderFilmStrip(const std::vector<const motion::BodyMotion*>& motions,
                                              const body::BodyModel& model, const FilmStripOptions& options = {});

struct AnimationOptions {
  double fps = 15.0;      // animation frames per second of motion
  int max_frames = 900;   // refuse longer animations (a minute at 15 fps)
  int tile_width = 240;   // pixels per body picture
  int tile_height = 360;
  bool side_view = true;  // each motion from the front and from its left
  absl::Status Validate() const;
};

// An animation of the rows side by side (each from the front, then the
// side), one image per 1/fps of the first row's duration, every row at the
// same fraction of its own. Each picture keeps one scale through the whole
// animation and follows the body across the floor, so it is seen to move.
absl::StatusOr<std::vector<render::Image>> RenderAnimation(const std::vector<FilmStripRow>& rows,
                                                           const body::BodyModel* model,
                                                           const AnimationOptions& options = {});

// The source skeleton of a retargeted clip as Retarget saw it (every joint
// of the file, target axes and metres), its mapped joints marked: SMPL's
// left side blue, right red, the middle green, unmapped joints grey.
SkeletonTrack SourceSkeletonTrack(const motion::RetargetTrace& trace);

// The colour SourceSkeletonTrack marks a mapped SMPL joint with.
std::array<uint8_t, 3> MappedJointColour(int64_t smpl_joint);

}  // namespace motionprior::tools

#endif  // MOTIONPRIOR_TOOLS_SUPPORT_FILM_STRIP_H_
