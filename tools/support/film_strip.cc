#include "tools/support/film_strip.h"

#include <ATen/ATen.h>

#include <algorithm>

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

}  // namespace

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
  return CatchTorchErrors("RenderFilmStrip", [&]() -> absl::StatusOr<render::Image> {
    render::RenderOptions tile;
    tile.width = options.tile_width;
    tile.height = options.tile_height;
    const int views = options.side_view ? 2 : 1;
    render::Image strip;
    strip.width = tile.width * options.frames;
    strip.height = tile.height * views * static_cast<int>(rows.size());
    strip.rgb.assign(static_cast<size_t>(strip.width) * strip.height * 3, 255);
    std::vector<int64_t> body_faces;
    if (model != nullptr) {
      const at::Tensor faces = model->data().faces.to(at::kLong).contiguous();
      body_faces.assign(faces.data_ptr<int64_t>(), faces.data_ptr<int64_t>() + faces.numel());
    }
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
