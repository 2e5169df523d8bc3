// motionprior-import: one capture file -> BodyMotion .npz / BVH in the body
// skeleton / OBJ frames, with the retargeting quality report.
//
//   motionprior-import ../shared/data/mocap/cmu_mb/02_01.bvh.gz --rig cmu_mb
//       --npz out/02_01.npz --bvh out/02_01_smpl.bvh --obj-dir out/02_01_obj --every-nth 10
//   motionprior-import ../shared/data/mocap/cmu_mb/02_01.bvh.gz --rig cmu_mb --glb out/02_01.glb
//   motionprior-import new_rig_take.bvh --suggest-map --rig new_rig --map-out joint_maps/new_rig.json
#include <CLI/CLI.hpp>
#include <cstdio>

#include "core/body/body_model.h"
#include "core/io/plain_files.h"
#include "core/motion/body_motion_io.h"
#include "core/motion/bvh_export.h"
#include "core/motion/clip_importer.h"
#include "core/motion/gltf_export.h"
#include "core/motion/joint_map_suggestion.h"
#include "core/motion/mesh_export.h"
#include "core/motion/resample.h"
#include "core/motion/retarget_quality.h"
#include "core/render/png.h"
#include "tools/support/corpus_inputs.h"
#include "tools/support/film_strip.h"
#include "tools/support/program.h"

namespace mm = motionprior::motion;

namespace {

namespace program = motionprior::program;
constexpr char kProgram[] = "motionprior-import";

// --suggest-map: the proposed joint map as JSON (stdout or `out_path`), and
// what it is sure of on stderr.
// The skeleton's rest (zero) pose and first frame in the suggestion's axes,
// scaled to a 1.7 m person whatever the file's unit, the suggested joints
// marked as in the import's strip.
motionprior::tools::SkeletonTrack SuggestionTrack(const mm::SkeletonMotion& skeleton,
                                                  const mm::JointMapSuggestion& suggestion) {
  std::vector<std::array<uint8_t, 3>> colours(skeleton.num_joints(), {185, 185, 185});
  for (size_t k = 0; k < suggestion.joints.size(); ++k) {
    if (!suggestion.joints[k]) continue;
    if (auto j = skeleton.FindJoint(suggestion.joints[k]->source)) {
      colours[*j] = motionprior::tools::MappedJointColour(static_cast<int64_t>(k));
    }
  }
  motionprior::tools::SkeletonTrack track;
  mm::SkeletonPose pose;
  for (int which = 0; which < 2; ++which) {
    if (which == 0) {
      mm::ComputePoseWith(skeleton, std::vector<Eigen::Matrix3d>(skeleton.num_joints(), Eigen::Matrix3d::Identity()),
                          Eigen::Vector3d::Zero(), &pose);
    } else {
      mm::ComputePose(skeleton, 0, &pose);
    }
    double lo = 1e30, hi = -1e30;
    for (const Eigen::Vector3d& p : pose.positions) {
      const double up = (suggestion.source_to_target * p).y();
      lo = std::min(lo, up), hi = std::max(hi, up);
    }
    const double scale = hi > lo ? 1.7 / (hi - lo) : 1.0;
    motionprior::render::StickFigure figure;
    figure.parents = skeleton.parents;
    figure.joint_colours = colours;
    for (const Eigen::Vector3d& p : pose.positions) {
      const Eigen::Vector3d q = suggestion.source_to_target * p * scale;
      figure.joints.push_back({q.x(), q.y(), q.z()});
    }
    track.timestamps.push_back(which);
    track.frames.push_back(std::move(figure));
  }
  return track;
}

int SuggestMap(const mm::ClipRequest& request, const std::string& out_path, const std::string& png_path) {
  mm::ClipImporter reader(nullptr, nullptr);
  auto skeleton = reader.ReadSkeleton(request);
  if (!skeleton.ok()) return program::Fail(kProgram, skeleton.status());
  auto suggestion = mm::SuggestJointMap(*skeleton);
  if (!suggestion.ok()) return program::Fail(kProgram, suggestion.status());
  std::string rig = request.rig;
  if (rig.empty()) {
    rig = request.path.substr(request.path.find_last_of('/') + 1);
    rig = rig.substr(0, rig.find('.'));
  }
  const std::string json = suggestion->ToJson(rig);
  if (out_path.empty()) {
    std::fputs(json.c_str(), stdout);
  } else if (absl::Status s = motionprior::io::WriteTextFile(out_path, json); !s.ok()) {
    return program::Fail(kProgram, s);
  }
  const auto& names = motionprior::body::SmplJointNames();
  std::fprintf(stderr, "%s: %lld joints; left and right from the %s\n", request.path.c_str(),
               static_cast<long long>(skeleton->num_joints()), suggestion->sides_from.c_str());
  for (size_t k = 0; k < names.size(); ++k) {
    if (const auto& joint = suggestion->joints[k]) {
      std::fprintf(stderr, "  %-15s <- %-28s %s\n", std::string(names[k]).c_str(), joint->source.c_str(),
                   joint->confidence >= 0.9 ? "name and place" : "place only: check it");
    }
  }
  for (const std::string& line : suggestion->unplaced) std::fprintf(stderr, "  unplaced: %s\n", line.c_str());
  if (!out_path.empty()) std::fprintf(stderr, "wrote %s\n", out_path.c_str());
  if (!png_path.empty()) {
    const motionprior::tools::SkeletonTrack track = SuggestionTrack(*skeleton, *suggestion);
    motionprior::tools::FilmStripOptions options;
    options.frames = 2;
    auto strip = motionprior::tools::RenderFilmStrip({{nullptr, &track}}, /*model=*/nullptr, options);
    if (!strip.ok()) return program::Fail(kProgram, strip.status());
    if (absl::Status s = motionprior::render::WritePng(png_path, *strip); !s.ok()) return program::Fail(kProgram, s);
    std::fprintf(stderr, "wrote %s (the rest pose, then frame 0: left blue, right red, middle green, unmapped grey)\n",
                 png_path.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Import one motion file (BVH, ASF/AMC, AMASS .npz) onto the body model"};
  mm::ClipRequest request;
  std::string format, model_path = "models/open_body.npz", joint_maps = mm::DefaultJointMapDir();
  std::string npz_out, bvh_out, glb_out, obj_dir, png_out;
  double resample_fps = 0, bvh_scale = 1.0;
  int every_nth = 1;
  mm::RetargetOptions retarget;
  bool no_fit_betas = false, per_bone = false, suggest_map = false;
  std::string map_out;
  app.add_option("input", request.path, "motion file (.bvh[.gz], .amc[.gz], AMASS .npz)")->required();
  app.add_option("--rig", request.rig, "joint map name (e.g. cmu_mb, cmu_daz, cmu_iclone_cc, hdm05)");
  app.add_option("--format", format, "bvh, amc or amass (default: from the file name)");
  app.add_option("--asf", request.asf_path, "ASF skeleton of an AMC file (default: found beside it or in ../asf)");
  app.add_option("--fps", request.fps, "true frame rate, overriding the file's header");
  app.add_option("--trim", retarget.trim_start_frames, "frames to drop at the start (-1: the joint map's value)");
  app.add_option("--model", model_path, "body model .npz");
  app.add_option("--joint-maps", joint_maps, "folder of <rig>.json joint maps");
  app.add_option("--resample-fps", resample_fps, "resample the result to this rate (0: keep)");
  app.add_option("--npz", npz_out, "write the BodyMotion here (.npz)");
  app.add_option("--bvh", bvh_out, "write the motion as BVH in the body skeleton");
  app.add_option("--bvh-scale", bvh_scale, "BVH length unit per metre (100: centimetres)");
  app.add_option("--glb", glb_out, "write the motion as a skinned, animated body mesh (binary glTF 2.0)");
  app.add_option("--obj-dir", obj_dir, "write a mesh (OBJ) per frame into this folder");
  app.add_option("--every-nth", every_nth, "with --obj-dir: every n-th frame");
  app.add_option("--png", png_out,
                 "render a strip of 6 frames (front and side) to this PNG: the file's skeleton (mapped joints marked: "
                 "left blue, right red, middle green, unmapped grey) above the body; with --suggest-map, the rest "
                 "pose and the first frame with the suggested joints marked");
  app.add_flag("--no-fit-betas", no_fit_betas, "keep beta = 0");
  app.add_flag("--per-bone", per_bone, "print the error of every bone");
  app.add_flag("--suggest-map", suggest_map,
               "instead of importing: propose a joint map for the file's rig from its hierarchy (JSON on stdout)");
  app.add_option("--map-out", map_out, "with --suggest-map: write the proposed map to this file");
  if (std::optional<int> exit = motionprior::program::ParseCommandLine(app, argc, argv)) return *exit;
  retarget.fit_betas = !no_fit_betas;
  auto parsed_format = mm::ParseMotionFormat(format);
  if (!parsed_format.ok()) return program::Fail(kProgram, parsed_format.status());
  request.format = *parsed_format;
  if (suggest_map) return SuggestMap(request, map_out, png_out);

  auto inputs = motionprior::tools::LoadImportInputs(model_path, joint_maps);
  if (!inputs.ok()) return program::Fail(kProgram, inputs.status());
  const motionprior::body::BodyModel* model = &(*inputs)->body;
  mm::ClipImporter importer = (*inputs)->Importer(retarget);
  mm::RetargetSummary summary;
  mm::RetargetTrace trace;
  auto motion = importer.Import(request, &summary, &trace);
  if (!motion.ok()) return program::Fail(kProgram, motion.status());
  std::printf("%s\n", summary.BriefReport().c_str());
  if (!trace.positions.empty()) {  // retargeted (not AMASS)
    auto quality = mm::AssessRetargetQuality(trace, *motion, *model);
    if (!quality.ok()) return program::Fail(kProgram, quality.status());
    std::printf("%s\n", quality->Report().c_str());
  }
  if (per_bone) {
    for (const mm::BoneError& b : summary.bones) {
      if (b.count == 0) {
        std::printf("  %-30s %s not checked: zero length in the source\n", b.name.c_str(),
                    b.structural ? "(structural)" : "            ");
        continue;
      }
      std::printf("  %-30s %s mean %7.3f max %7.3f deg\n", b.name.c_str(),
                  b.structural ? "(structural)" : "            ", b.mean(), b.max_degrees);
    }
  }
  if (resample_fps > 0) {
    auto resampled = mm::ResampleToFps(*motion, resample_fps);
    if (!resampled.ok()) return program::Fail(kProgram, resampled.status());
    motion = std::move(resampled);
  }
  if (!npz_out.empty()) {
    if (absl::Status s = mm::WriteBodyMotionNpz(npz_out, *motion); !s.ok()) return program::Fail(kProgram, s);
    std::printf("wrote %s (%lld frames)\n", npz_out.c_str(), static_cast<long long>(motion->num_frames()));
  }
  if (!bvh_out.empty()) {
    mm::BvhExportOptions options;
    options.unit_scale = bvh_scale;
    if (absl::Status s = mm::WriteBodyMotionBvh(bvh_out, *motion, *model, options); !s.ok()) {
      return program::Fail(kProgram, s);
    }
    std::printf("wrote %s\n", bvh_out.c_str());
  }
  if (!glb_out.empty()) {
    if (absl::Status s = mm::WriteBodyMotionGlb(glb_out, *motion, *model); !s.ok()) return program::Fail(kProgram, s);
    std::printf("wrote %s\n", glb_out.c_str());
  }
  if (!obj_dir.empty()) {
    mm::MeshSequenceOptions options;
    options.every_nth = every_nth;
    auto written = mm::WriteMeshSequence(obj_dir, *motion, *model, options);
    if (!written.ok()) return program::Fail(kProgram, written.status());
    std::printf("wrote %lld meshes to %s\n", static_cast<long long>(*written), obj_dir.c_str());
  }
  if (!png_out.empty()) {
    // The file's skeleton (mapped joints marked) above the body it became.
    const motionprior::tools::SkeletonTrack source = motionprior::tools::SourceSkeletonTrack(trace);
    std::vector<motionprior::tools::FilmStripRow> rows;
    if (!source.frames.empty()) rows.push_back({nullptr, &source});
    rows.push_back({&*motion, nullptr});
    auto strip = motionprior::tools::RenderFilmStrip(rows, model);
    if (!strip.ok()) return program::Fail(kProgram, strip.status());
    if (absl::Status s = motionprior::render::WritePng(png_out, *strip); !s.ok()) return program::Fail(kProgram, s);
    std::printf("wrote %s\n", png_out.c_str());
  }
  return 0;
}
