#include "server/completion_input.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/completion/heading_candidates.h"
#include "core/util/status_macros.h"

namespace motionprior::server {

absl::Status CompletionInputChecker::Add(const v1::PointCloudFrame& frame, absl::string_view field) {
  if (frames_ >= config_.max_frames) {
    return absl::ResourceExhaustedError(absl::StrCat(field, ": more than ", config_.max_frames,
                                                     " frames (completion.max_frames)"));
  }
  const v1::FloatArray& points = frame.points_m();
  if (points.shape_size() != 2 || points.shape(1) != 3 || points.shape(0) < 0) {
    return absl::InvalidArgumentError(absl::StrCat(field, ".points_m.shape: expected [P, 3], got [",
                                                   absl::StrJoin(points.shape(), ", "), "]"));
  }
  const int64_t count = points.shape(0);
  if (count == 0) return absl::InvalidArgumentError(absl::StrCat(field, ".points_m: empty point cloud (P = 0)"));
  if (count > config_.max_points_per_frame) {
    return absl::ResourceExhaustedError(absl::StrCat(field, ".points_m: ", count, " points exceed the limit of ",
                                                     config_.max_points_per_frame,
                                                     " per frame (completion.max_points_per_frame)"));
  }
  if (points.values_size() != count * 3) {
    return absl::InvalidArgumentError(absl::StrCat(field, ".points_m.values: ", points.values_size(),
                                                   " values for shape [", count, ", 3] (", count * 3, " expected)"));
  }
  for (int i = 0; i < points.values_size(); ++i) {
    if (!std::isfinite(points.values(i))) {
      return absl::InvalidArgumentError(absl::StrCat(field, ".points_m.values[", i, "]: ",
                                                     std::isnan(points.values(i)) ? "NaN" : "infinite", " (point ",
                                                     i / 3, ", ", std::string(1, "xyz"[i % 3]), ")"));
    }
  }
  if (points_ + count > config_.max_total_points) {
    return absl::ResourceExhaustedError(absl::StrCat(field, ".points_m: more than ", config_.max_total_points,
                                                     " points in all frames (completion.max_total_points)"));
  }
  const double t = frame.timestamp_s();
  if (!std::isfinite(t)) return absl::InvalidArgumentError(absl::StrCat(field, ".timestamp_s: not a finite number"));
  if (frames_ > 0 && !(t > last_time_s_)) {
    return absl::InvalidArgumentError(absl::StrCat(field, ".timestamp_s: ", t, " s is not after ", last_field_,
                                                   ".timestamp_s = ", last_time_s_,
                                                   " s (timestamps must be strictly increasing)"));
  }
  if (frames_ == 0) first_time_s_ = t;
  if (t - first_time_s_ > config_.max_duration_s) {
    return absl::ResourceExhaustedError(absl::StrCat(field, ".timestamp_s: the frames span ", t - first_time_s_,
                                                     " s, more than ", config_.max_duration_s,
                                                     " s (completion.max_duration_s)"));
  }
  last_time_s_ = t;
  last_field_ = std::string(field);
  ++frames_;
  points_ += count;
  return absl::OkStatus();
}

absl::StatusOr<JobInputSummary> CompletionInputChecker::Finish(absl::string_view field) const {
  if (frames_ < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": completion needs at least 2 frames (point clouds), got ", frames_));
  }
  JobInputSummary summary;
  summary.num_frames = frames_;
  summary.num_points = points_;
  summary.duration_s = last_time_s_ - first_time_s_;
  return summary;
}

absl::Status ResolveCompletionOptions(const CompletionConfig& config, v1::CompletionOptions* options,
                                      absl::string_view field) {
  auto error = [&](const char* name, const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat(field, ".", name, ": ", what));
  };
  if (options->max_iterations() < 0) return error("max_iterations", "must be >= 0 (0: the server's default)");
  if (options->max_iterations() == 0) options->set_max_iterations(config.default_iterations);
  if (options->max_iterations() > config.max_iterations) {
    return absl::ResourceExhaustedError(absl::StrCat(field, ".max_iterations: ", options->max_iterations(),
                                                     " exceeds the limit of ", config.max_iterations,
                                                     " (completion.max_iterations)"));
  }
  if (!(options->learning_rate() >= 0) || !std::isfinite(options->learning_rate())) {
    return error("learning_rate", "must be > 0 (0: the default)");
  }
  if (options->has_prior_weight() && (!(options->prior_weight() >= 0) || !std::isfinite(options->prior_weight()))) {
    return error("prior_weight", "must be >= 0");
  }
  if (options->has_function_tolerance() &&
      (!(options->function_tolerance() >= 0) || !std::isfinite(options->function_tolerance()))) {
    return error("function_tolerance", "must be >= 0");
  }
  if (options->patience() < 0) return error("patience", "must be >= 1 (0: the default)");
  if (options->starts() < 0 || options->starts() > completion::kHeadingCandidates) {
    return error("starts", absl::StrCat("must be in 1..", completion::kHeadingCandidates, " (0: the default)"));
  }
  if (options->finalists() < 0 || options->finalists() > completion::kHeadingCandidates) {
    return error("finalists", absl::StrCat("must be in 1..", completion::kHeadingCandidates, " (0: the default)"));
  }
  if (options->has_chamfer_vertices() && options->chamfer_vertices() < 0) {
    return error("chamfer_vertices", "must be >= 0 (0: every vertex)");
  }
  if (options->has_repair_passes() &&
      (options->repair_passes() < 0 || options->repair_passes() > kMaxRepairPasses)) {
    return error("repair_passes", absl::StrCat("must be in 0..", kMaxRepairPasses));
  }
  if (!options->has_per_frame_start()) options->set_per_frame_start(config.default_per_frame_start);
  if (!options->has_repair_passes()) options->set_repair_passes(config.default_repair_passes);
  return absl::OkStatus();
}

absl::StatusOr<JobInputSummary> CheckCompleteRequest(const CompletionConfig& config, v1::CompleteRequest* request) {
  CompletionInputChecker checker(config);
  for (int f = 0; f < request->frames_size(); ++f) {
    MP_RETURN_IF_ERROR(checker.Add(request->frames(f), absl::StrCat("frames[", f, "]")));
  }
  MP_ASSIGN_OR_RETURN(JobInputSummary summary, checker.Finish("frames"));
  MP_RETURN_IF_ERROR(ResolveCompletionOptions(config, request->mutable_options(), "options"));
  return summary;
}

}  // namespace motionprior::server
