#include "tools/support/film_strip.h"

#include <ATen/ATen.h>

#include <algorithm>
#include <cmath>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/body/smpl_skeleton.h"
#include "core/render/rasterizer.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::tools {
namespace {

// The index of the time nearest to `fraction` of the span of `t`.
int64_t NearestIndex(const std::vector<double>& t, double fraction) {
  const double target = t.front() + fraction * (t.back() - t.front());
  int64_t best = 0;
  for (size_t i = 1; i < t.size(); ++i) {
    if (std::abs(t[i] - target) < std::abs(t[best] - target)) best = static_cast<int64_t>(i);
  }
  return best;
}

void Paste(const render::Image& tile, int x0, int y0, render::Image* strip) {
  for (int y = 0; y < tile.height; ++y) {
    std::copy(tile.rgb.begin() + static_cast<size_t>(y) * tile.width * 3,
              tile.rgb.begin() + static_cast<size_t>(y + 1) * tile.width * 3,
              strip->rgb.begin() + (static_cast<size_t>(y0 + y) * strip->width + x0) * 3);
  }
}

std::vector<double> Timestamps(const FilmStripRow& row) {
  if (row.skeleton != nullptr) return row.skeleton->timestamps;
  const at::Tensor t = row.body->timestamps.to(at::kDouble).contiguous();
  return std::vector<double>(t.data_ptr<double>(), t.data_ptr<double>() + t.numel());
}

// The mesh of `row` at frame `f`: the skinned body or the stick figure.
absl::StatusOr<render::ColouredMesh> RowMesh(const FilmStripRow& row, int64_t f, const body::BodyModel* model,
                                             const std::vector<int64_t>& body_faces) {
  if (row.skeleton != nullptr) return render::StickFigureMesh(row.skeleton->frames[f]);
  const motion::BodyMotion& m = *row.body;
  MP_ASSIGN_OR_RETURN(
      body::PosedBody posed,
      model->Pose(m.betas.unsqueeze(0), motion::ModelledToSmplRotations(m.rotations.narrow(0, f, 1)).unsqueeze(0),
                 m.translation.narrow(0, f, 1).unsqueeze(0)));
  const at::Tensor v = posed.vertices[0][0].to(at::kDouble).contiguous();
  render::ColouredMesh mesh;
  mesh.vertices.assign(v.data_ptr<double>(), v.data_ptr<double>() + v.numel());
  mesh.faces = body_faces;
  return mesh;
}

// A box around `mesh` (lowest and highest corner).
std::array<render::Vec3, 2> Bounds(const render::ColouredMesh& mesh) {
  std::array<render::Vec3, 2> box{render::Vec3{1e30, 1e30, 1e30}, render::Vec3{-1e30, -1e30, -1e30}};
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    box[0][i % 3] = std::min(box[0][i % 3], mesh.vertices[i]);
    box[1][i % 3] = std::max(box[1][i % 3], mesh.vertices[i]);
  }
  return box;
}

absl::Status ValidateRows(const std::vector<FilmStripRow>& rows, const body::BodyModel* model) {
  if (rows.empty()) return absl::InvalidArgumentError("film strip: no motion to draw");
  for (const FilmStripRow& row : rows) {
    if ((row.body == nullptr) == (row.skeleton == nullptr)) {
      return absl::InvalidArgumentError("film strip: each row is a body motion or a skeleton");
    }
    if (row.body != nullptr) {
      if (model == nullptr) return absl::InvalidArgumentError("film strip: a body row needs the body model");
      MP_RETURN_IF_ERROR(motion::ValidateBodyMotion(*row.body));
    }
    if (row.skeleton != nullptr &&
        (row.skeleton->frames.empty() || row.skeleton->frames.size() != row.skeleton->timestamps.size())) {
      return absl::InvalidArgumentError(absl::StrCat("film strip: a skeleton of ", row.skeleton->frames.size(),
                                                     " poses with ", row.skeleton->timestamps.size(), " timestamps"));
    }
  }
  return absl::OkStatus();
}

std::vector<int64_t> BodyFaces(const body::BodyModel* model) {
  if (model == nullptr) return {};
  const at::Tensor faces = model->data().faces.to(at::kLong).contiguous();
  return std::vector<int64_t>(faces.data_ptr<int64_t>(), faces.data_ptr<int64_t>() + faces.numel());
}

}  // namespace

absl::Status AnimationOptions::Validate() const {
  if (!(fps >= 1 && fps <= 50)) return absl::InvalidArgumentError(absl::StrCat("animation fps: 1-50, got ", fps));
  if (max_frames < 1) return absl::InvalidArgumentError(absl::StrCat("animation max_frames: >= 1, got ", max_frames));
  if (tile_width < 16 || tile_height < 16 || tile_width > 2048 || tile_height > 2048) {
    return absl::InvalidArgumentError(
        absl::StrCat("tile size: 16-2048 pixels a side, got ", tile_width, " x ", tile_height));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<render::Image>> RenderAnimation(const std::vector<FilmStripRow>& rows,
                                                           const body::BodyModel* model,
                                                           const AnimationOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(ValidateRows(rows, model));
  return CatchTorchErrors("RenderAnimation", [&]() -> absl::StatusOr<std::vector<render::Image>> {
    const std::vector<double> first = Timestamps(rows[0]);
    const double duration = first.back() - first.front();
    // A tenth of a millisecond of slack: float32 timestamps end a 1 s motion at 0.99999994 s.
    const int64_t count = static_cast<int64_t>(std::floor(duration * options.fps + 1e-4)) + 1;
    if (count > options.max_frames) {
      return absl::InvalidArgumentError(absl::StrCat("animation: ", duration, " s at ", options.fps, " fps is ", count,
                                                     " frames, more than ", options.max_frames,
                                                     " (draw less with --from / --to, or lower the fps)"));
    }
    const std::vector<int64_t> body_faces = BodyFaces(model);
    // Every row's meshes first: the scale of a row's pictures is the largest
    // extent its body takes in any frame.
    std::vector<std::vector<render::ColouredMesh>> meshes(rows.size());
    std::vector<render::Vec3> extent(rows.size(), render::Vec3{0, 0, 0});
    std::vector<std::array<double, 2>> heights(rows.size(), {1e30, -1e30});
    for (size_t r = 0; r < rows.size(); ++r) {
      const std::vector<double> t = Timestamps(rows[r]);
      for (int64_t i = 0; i < count; ++i) {
        const double fraction = count > 1 && duration > 0 ? (static_cast<double>(i) / options.fps) / duration : 0.0;
        MP_ASSIGN_OR_RETURN(render::ColouredMesh mesh,
                            RowMesh(rows[r], NearestIndex(t, std::min(fraction, 1.0)), model, body_faces));
        const auto box = Bounds(mesh);
        for (int k = 0; k < 3; ++k) extent[r][k] = std::max(extent[r][k], box[1][k] - box[0][k]);
        heights[r] = {std::min(heights[r][0], box[0][1]), std::max(heights[r][1], box[1][1])};
        meshes[r].push_back(std::move(mesh));
      }
    }
    const int views = options.side_view ? 2 : 1;
    std::vector<render::Image> frames;
    for (int64_t i = 0; i < count; ++i) {
      render::Image frame;
      frame.width = options.tile_width * views * static_cast<int>(rows.size());
      frame.height = options.tile_height;
      frame.rgb.assign(static_cast<size_t>(frame.width) * frame.height * 3, 255);
      for (size_t r = 0; r < rows.size(); ++r) {
        const render::ColouredMesh& mesh = meshes[r][i];
        const auto box = Bounds(mesh);
        render::RenderOptions tile;
        tile.width = options.tile_width;
        tile.height = options.tile_height;
        // Centred on the body across the floor, the floor-to-top range of the
        // whole animation upright, the largest extent across.
        const double cx = 0.5 * (box[0][0] + box[1][0]), cz = 0.5 * (box[0][2] + box[1][2]);
        const double half = 0.5 * std::max(extent[r][0], extent[r][2]);
        tile.frame_box = std::array<render::Vec3, 2>{render::Vec3{cx - half, heights[r][0], cz - half},
                                                     render::Vec3{cx + half, heights[r][1], cz + half}};
        for (int view = 0; view < views; ++view) {
          MP_ASSIGN_OR_RETURN(render::Image image,
                              render::RenderMesh(mesh.vertices, mesh.faces,
                                                 view == 0 ? render::FrontCamera() : render::SideCamera(), tile,
                                                 mesh.face_colours));
          Paste(image, (static_cast<int>(r) * views + view) * options.tile_width, 0, &frame);
        }
      }
      frames.push_back(std::move(frame));
    }
    return frames;
  });
}

absl::Status FilmStripOptions::Validate() const {
  if (frames < 1 || frames > 64) return absl::InvalidArgumentError(absl::StrCat("frames: 1-64, got ", frames));
  if (tile_width < 16 || tile_height < 16 || tile_width > 4096 || tile_height > 4096) {
    return absl::InvalidArgumentError(
        absl::StrCat("tile size: 16-4096 pixels a side, got ", tile_width, " x ", tile_height));
  }
  return absl::OkStatus();
}

absl::StatusOr<render::Image> RenderFilmStrip(const std::vector<FilmStripRow>& rows, const body::BodyModel* model,
                                              const FilmStripOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(ValidateRows(rows, model));
  return CatchTorchErrors("RenderFilmStrip", [&]() -> absl::StatusOr<render::Image> {
    render::RenderOptions tile;
    tile.width = options.tile_width;
    tile.height = options.tile_height;
    const int views = options.side_view ? 2 : 1;
    render::Image strip;
    strip.width = tile.width * options.frames;
    strip.height = tile.height * views * static_cast<int>(rows.size());
    strip.rgb.assign(static_cast<size_t>(strip.width) * strip.height * 3, 255);
    const std::vector<int64_t> body_faces = BodyFaces(model);
    for (size_t r = 0; r < rows.size(); ++r) {
      const std::vector<double> t = Timestamps(rows[r]);
      for (int i = 0; i < options.frames; ++i) {
        const int64_t f = NearestIndex(t, options.frames > 1 ? static_cast<double>(i) / (options.frames - 1) : 0.0);
        MP_ASSIGN_OR_RETURN(const render::ColouredMesh mesh, RowMesh(rows[r], f, model, body_faces));
        for (int view = 0; view < views; ++view) {
          MP_ASSIGN_OR_RETURN(render::Image image,
                              render::RenderMesh(mesh.vertices, mesh.faces,
                                                 view == 0 ? render::FrontCamera() : render::SideCamera(), tile,
                                                 mesh.face_colours));
          Paste(image, i * tile.width, (static_cast<int>(r) * views + view) * tile.height, &strip);
        }
      }
    }
    return strip;
  });
}

absl::StatusOr<render::Image> RenderFilmStrip(const std::vector<const motion::BodyMotion*>& motions,
                                              const body::BodyModel& model, const FilmStripOptions& options) {
  std::vector<FilmStripRow> rows;
  for (const motion::BodyMotion* m : motions) rows.push_back({m, nullptr});
  return RenderFilmStrip(rows, &model, options);
}

std::array<uint8_t, 3> MappedJointColour(int64_t smpl_joint) {
  const absl::string_view name = body::SmplJointNames()[smpl_joint];
  if (absl::StartsWith(name, "left_")) return {40, 90, 220};
  if (absl::StartsWith(name, "right_")) return {215, 45, 40};
  return {40, 160, 60};
}

SkeletonTrack SourceSkeletonTrack(const motion::RetargetTrace& trace) {
  SkeletonTrack track;
  const size_t joints = trace.source_parents.size();
  std::vector<std::array<uint8_t, 3>> colours(joints, {185, 185, 185});
  for (int64_t k = 0; k < body::kSmplNumJoints; ++k) {
    if (trace.source_of[k] >= 0) colours[trace.source_of[k]] = MappedJointColour(k);
  }
  for (size_t f = 0; f < trace.source_joints.size(); ++f) {
    track.timestamps.push_back(static_cast<double>(f) / trace.fps);
    render::StickFigure figure;
    figure.parents = trace.source_parents;
    figure.joint_colours = colours;
    for (const Eigen::Vector3d& p : trace.source_joints[f]) figure.joints.push_back({p.x(), p.y(), p.z()});
    track.frames.push_back(std::move(figure));
  }
  return track;
}

}  // namespace motionprior::tools
