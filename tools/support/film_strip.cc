#include "tools/support/film_strip.h"

#include <ATen/ATen.h>

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "core/render/rasterizer.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::tools {
namespace {

// The frame of `motion` nearest to `fraction` of its duration.
int64_t FrameAt(const motion::BodyMotion& motion, double fraction) {
  const at::Tensor t = motion.timestamps.to(at::kDouble);
  const double target = t[0].item<double>() + fraction * motion.duration();
  return (t - target).abs().argmin().item<int64_t>();
}

void Paste(const render::Image& tile, int x0, int y0, render::Image* strip) {
  for (int y = 0; y < tile.height; ++y) {
    std::copy(tile.rgb.begin() + static_cast<size_t>(y) * tile.width * 3,
              tile.rgb.begin() + static_cast<size_t>(y + 1) * tile.width * 3,
              strip->rgb.begin() + (static_cast<size_t>(y0 + y) * strip->width + x0) * 3);
  }
}

}  // namespace

absl::Status FilmStripOptions::Validate() const {
  if (frames < 1 || frames > 64) return absl::InvalidArgumentError(absl::StrCat("frames: 1-64, got ", frames));
  if (tile_width < 16 || tile_height < 16 || tile_width > 4096 || tile_height > 4096) {
    return absl::InvalidArgumentError(
        absl::StrCat("tile size: 16-4096 pixels a side, got ", tile_width, " x ", tile_height));
  }
  return absl::OkStatus();
}

absl::StatusOr<render::Image> RenderFilmStrip(const std::vector<const motion::BodyMotion*>& motions,
                                              const body::BodyModel& model, const FilmStripOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  if (motions.empty()) return absl::InvalidArgumentError("film strip: no motion to draw");
  for (const motion::BodyMotion* m : motions) MP_RETURN_IF_ERROR(motion::ValidateBodyMotion(*m));
  return CatchTorchErrors("RenderFilmStrip", [&]() -> absl::StatusOr<render::Image> {
    render::RenderOptions tile;
    tile.width = options.tile_width;
    tile.height = options.tile_height;
    const int views = options.side_view ? 2 : 1;
    render::Image strip;
    strip.width = tile.width * options.frames;
    strip.height = tile.height * views * static_cast<int>(motions.size());
    strip.rgb.assign(static_cast<size_t>(strip.width) * strip.height * 3, 255);
    const at::Tensor faces = model.data().faces.to(at::kLong).contiguous();
    const std::vector<int64_t> face_list(faces.data_ptr<int64_t>(), faces.data_ptr<int64_t>() + faces.numel());
    for (size_t row = 0; row < motions.size(); ++row) {
      const motion::BodyMotion& m = *motions[row];
      for (int i = 0; i < options.frames; ++i) {
        const int64_t f = FrameAt(m, options.frames > 1 ? static_cast<double>(i) / (options.frames - 1) : 0.0);
        MP_ASSIGN_OR_RETURN(
            body::PosedBody posed,
            model.Pose(m.betas.unsqueeze(0), motion::ModelledToSmplRotations(m.rotations.narrow(0, f, 1)).unsqueeze(0),
                       m.translation.narrow(0, f, 1).unsqueeze(0)));
        const at::Tensor v = posed.vertices[0][0].to(at::kDouble).contiguous();
        const std::vector<double> vertices(v.data_ptr<double>(), v.data_ptr<double>() + v.numel());
        for (int view = 0; view < views; ++view) {
          MP_ASSIGN_OR_RETURN(
              render::Image image,
              render::RenderMesh(vertices, face_list, view == 0 ? render::FrontCamera() : render::SideCamera(), tile));
          Paste(image, i * tile.width, (static_cast<int>(row) * views + view) * tile.height, &strip);
        }
      }
    }
    return strip;
  });
}

}  // namespace motionprior::tools
