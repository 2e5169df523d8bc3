// motionprior-render: film strips and animations of motion files, for
// looking rather than reading (tools/support/film_strip.h): any BodyMotion
// .npz (motionprior-import --npz, a decoded motion) or capture file the
// importers read (with --rig), one after another: in a PNG each as a row of
// bodies from the front and the side at the same fractions of its duration,
// in an animated GIF side by side.
//
//   motionprior-render walk.npz -o walk.png --gif walk.gif
//   motionprior-render take.bvh.gz --rig cmu_mb completed.npz -o take_vs_completed.png --frames 8 --from 2 --to 6
//   motionprior-render take.bvh.gz --rig cmu_mb --source --gif take.gif   (the file's skeleton beside its body)
#include <ATen/ATen.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <optional>

#include "absl/strings/str_cat.h"
#include "core/body/body_model.h"
#include "core/motion/body_motion_io.h"
#include "core/motion/clip_importer.h"
#include "core/render/gif.h"
#include "core/render/png.h"
#include "tools/support/corpus_inputs.h"
#include "tools/support/film_strip.h"
#include "tools/support/program.h"

namespace {

namespace mm = motionprior::motion;
namespace program = motionprior::program;
constexpr char kProgram[] = "motionprior-render";

// The frames of `motion` with timestamps in [from, to] (seconds, as in the file).
absl::StatusOr<mm::BodyMotion> Crop(const mm::BodyMotion& motion, double from, double to, const std::string& path) {
  const at::Tensor t = motion.timestamps.to(at::kDouble);
  const at::Tensor keep = ((t >= from - 1e-9) & (t <= to + 1e-9)).nonzero().view(-1);
  if (keep.numel() < 2) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": fewer than 2 frames between --from ", from, " and --to ",
                                                   to, " s (it spans ", t[0].item<double>(), "-",
                                                   t[-1].item<double>(), " s)"));
  }
  mm::BodyMotion out = motion;
  out.rotations = motion.rotations.index_select(0, keep);
  out.translation = motion.translation.index_select(0, keep);
  out.timestamps = motion.timestamps.index_select(0, keep);
  return out;
}

// The poses of `track` with timestamps in [from, to] (at least one).
motionprior::tools::SkeletonTrack CropTrack(const motionprior::tools::SkeletonTrack& track, double from, double to) {
  motionprior::tools::SkeletonTrack out;
  for (size_t i = 0; i < track.frames.size(); ++i) {
    if (track.timestamps[i] < from - 1e-9 || track.timestamps[i] > to + 1e-9) continue;
    out.timestamps.push_back(track.timestamps[i]);
    out.frames.push_back(track.frames[i]);
  }
  if (out.frames.empty()) out = track;  // the motion's own crop reports the empty range
  return out;
}

bool IsBodyMotionNpz(const std::string& path) {
  return path.size() > 4 && path.compare(path.size() - 4, 4, ".npz") == 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Film strips (PNG) and animations (GIF) of motion files: BodyMotion .npz or capture files with --rig"};
  std::vector<std::string> inputs;
  std::string out_path, gif_path, rig, model_path = "models/open_body.npz", joint_maps = mm::DefaultJointMapDir();
  double fps = 0.0, from = -1e30, to = 1e30;
  motionprior::tools::FilmStripOptions options;
  bool no_side = false, with_source = false;
  double gif_fps = 15.0;
  app.add_option("inputs", inputs,
                 "motion files, one row each (.npz BodyMotion, .bvh[.gz], .amc[.gz], AMASS .npz "
                 "with --rig amass)")
      ->required();
  app.add_option("-o,--out", out_path, "the film strip PNG to write");
  app.add_option("--gif", gif_path, "an animated GIF to write: the motions side by side, front and side views");
  app.add_option("--gif-fps", gif_fps,
                 "frames per second of the GIF (2-50; GIF times in centiseconds, so 15 plays at 100/7 = 14.3)")
      ->capture_default_str();
  app.add_flag("--source", with_source,
               "draw each capture file's skeleton (mapped joints marked: left blue, right red, middle green, "
               "unmapped grey) before the body it is retargeted onto");
  app.add_option("--rig", rig, "joint map of the capture files among the inputs (e.g. cmu_mb)");
  app.add_option("--fps", fps, "true frame rate of the capture files, overriding their headers");
  app.add_option("--frames", options.frames, "bodies per row")->capture_default_str();
  app.add_option("--tile-width", options.tile_width, "pixels per body picture")->capture_default_str();
  app.add_option("--tile-height", options.tile_height, "pixels per body picture")->capture_default_str();
  app.add_flag("--no-side", no_side, "front views only");
  app.add_option("--from", from, "draw only from this time on (seconds, as in the files)");
  app.add_option("--to", to, "draw only up to this time (seconds, as in the files)");
  app.add_option("--model", model_path, "body model .npz")->capture_default_str();
  app.add_option("--joint-maps", joint_maps, "folder of <rig>.json joint maps");
  if (std::optional<int> exit = program::ParseCommandLine(app, argc, argv)) return *exit;
  options.side_view = !no_side;
  if (!(gif_fps >= 2 && gif_fps <= 50)) {
    return program::Fail(kProgram, absl::InvalidArgumentError(absl::StrCat("--gif-fps: 2-50, got ", gif_fps)));
  }
  if (out_path.empty() && gif_path.empty()) {
    return program::Fail(kProgram, absl::InvalidArgumentError("nothing to write: give -o PNG and/or --gif GIF"));
  }
  if (absl::Status s = options.Validate(); !s.ok()) return program::Fail(kProgram, s);

  auto loaded = motionprior::tools::LoadImportInputs(model_path, joint_maps);
  if (!loaded.ok()) return program::Fail(kProgram, loaded.status());
  const motionprior::body::BodyModel* model = &(*loaded)->body;
  mm::ClipImporter importer = (*loaded)->Importer();
  std::vector<mm::BodyMotion> motions;
  std::vector<std::optional<motionprior::tools::SkeletonTrack>> sources;
  for (const std::string& path : inputs) {
    absl::StatusOr<mm::BodyMotion> motion;
    if (IsBodyMotionNpz(path) && rig != "amass") {
      motion = mm::ReadBodyMotionNpz(path);
    } else if (rig.empty()) {
      return program::Fail(kProgram, absl::InvalidArgumentError(absl::StrCat(
                                         path,
                                         ": a capture file needs --rig (its joint map; see motionprior-import "
                                         "--suggest-map for a rig without one)")));
    } else {
      mm::RetargetTrace trace;
      motion = importer.Import(mm::ClipRequest{path, mm::MotionFormat::kAuto, rig, fps, ""}, nullptr,
                               with_source ? &trace : nullptr);
      if (motion.ok() && with_source && !trace.source_joints.empty()) {
        sources.resize(motions.size() + 1);
        sources.back() = CropTrack(motionprior::tools::SourceSkeletonTrack(trace), from, to);
      }
    }
    if (!motion.ok()) return program::Fail(kProgram, motion.status());
    auto cropped = Crop(*motion, from, to, path);
    if (!cropped.ok()) return program::Fail(kProgram, cropped.status());
    motions.push_back(*std::move(cropped));
    sources.resize(motions.size());
  }
  std::vector<motionprior::tools::FilmStripRow> rows;
  for (size_t i = 0; i < motions.size(); ++i) {
    if (sources[i]) rows.push_back({nullptr, &*sources[i]});
    rows.push_back({&motions[i], nullptr});
  }
  if (!out_path.empty()) {
    auto strip = motionprior::tools::RenderFilmStrip(rows, model, options);
    if (!strip.ok()) return program::Fail(kProgram, strip.status());
    if (absl::Status s = motionprior::render::WritePng(out_path, *strip); !s.ok()) return program::Fail(kProgram, s);
    std::printf("wrote %s (%d x %d: %zu rows, %d frames each)\n", out_path.c_str(), strip->width, strip->height,
                rows.size(), options.frames);
  }
  if (!gif_path.empty()) {
    // GIF counts time in centiseconds: sample at the rate it will play.
    const int delay = static_cast<int>(std::lround(100.0 / gif_fps));
    motionprior::tools::AnimationOptions animation;
    animation.fps = 100.0 / delay;
    animation.tile_width = options.tile_width;
    animation.tile_height = options.tile_height;
    animation.side_view = options.side_view;
    auto frames = motionprior::tools::RenderAnimation(rows, model, animation);
    if (!frames.ok()) return program::Fail(kProgram, frames.status());
    if (absl::Status s = motionprior::render::WriteAnimatedGif(gif_path, *frames, delay); !s.ok()) {
      return program::Fail(kProgram, s);
    }
    std::printf("wrote %s (%zu frames of %d x %d at %.4g fps)\n", gif_path.c_str(), frames->size(),
                frames->front().width, frames->front().height, 100.0 / delay);
  }
  return 0;
}
