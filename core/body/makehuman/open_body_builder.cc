#include "core/body/makehuman/open_body_builder.h"

#include <ATen/ATen.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/body/makehuman/macro_shape.h"
#include "core/body/makehuman/mesh_reduction.h"
#include "core/body/makehuman/shape_pca.h"
#include "core/body/makehuman/source_data.h"
#include "core/body/makehuman/t_pose.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::body::makehuman {
namespace {

constexpr double kMetresPerFileUnit = 0.1;  // hm08 is in decimetres

// Portable uniform draws (std distributions differ across libraries).
class Sampler {
 public:
  explicit Sampler(uint64_t seed) : rng_(seed) {}
  double Unit() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }
  double In(const Range& r) { return r.lo + (r.hi - r.lo) * Unit(); }
  double Exponential() { return -std::log(1.0 - Unit()); }

 private:
  std::mt19937_64 rng_;
};

double Stature(const RowMatrix& flat, int64_t row, const std::vector<int32_t>* subset = nullptr) {
  double lo = INFINITY, hi = -INFINITY;
  const int64_t n = subset ? static_cast<int64_t>(subset->size()) : flat.cols() / 3;
  for (int64_t i = 0; i < n; ++i) {
    const int64_t v = subset ? (*subset)[i] : i;
    const double y = flat(row, 3 * v + 1);
    lo = std::min(lo, y), hi = std::max(hi, y);
  }
  return hi - lo;
}

Positions Unflatten(const Eigen::VectorXd& flat) {
  Positions out(flat.size() / 3, 3);
  for (int64_t v = 0; v < out.rows(); ++v) out.row(v) = flat.segment<3>(3 * v).transpose();
  return out;
}

at::Tensor ToTensor(const RowMatrix& m) {
  return at::from_blob(const_cast<double*>(m.data()), {m.rows(), m.cols()}, at::kDouble).clone();
}

std::string WorstJoints(const JointRegressorFit& fit) {
  std::vector<std::pair<double, int64_t>> order;
  for (size_t j = 0; j < fit.joint_max_error_m.size(); ++j) order.push_back({fit.joint_max_error_m[j], j});
  std::sort(order.rbegin(), order.rend());
  std::string out = "largest joint errors (mm):";
  for (size_t i = 0; i < order.size() && i < 6; ++i) {
    absl::StrAppend(&out, " ", SmplJointNames()[order[i].second], " ", absl::StrFormat("%.1f", 1e3 * order[i].first));
  }
  return out;
}

// One mesh's vertices or joints made left-right symmetric into `row` of
// `out` (flattened x, y, z): the mean of each point and its mirror, x negated.
template <typename Points>
void WriteSymmetrized(const Points& points, const std::vector<int64_t>& mirror, int64_t row, RowMatrix* out) {
  for (int64_t v = 0; v < static_cast<int64_t>(mirror.size()); ++v) {
    const int64_t m = mirror[v];
    (*out)(row, 3 * v + 0) = 0.5 * (points(v, 0) - points(m, 0));
    (*out)(row, 3 * v + 1) = 0.5 * (points(v, 1) + points(m, 1));
    (*out)(row, 3 * v + 2) = 0.5 * (points(v, 2) + points(m, 2));
  }
}

// Shape samples: random macro parameters applied to the base mesh, re-posed
// to the T-pose and symmetrized; bodies outside stature_m are redrawn (at
// most 20 draws per sample). Flattened [N, 3V] vertices and [N, 72] joints.
struct ShapeSamples {
  RowMatrix vertices, joints;
  std::vector<double> statures;
};

absl::StatusOr<ShapeSamples> DrawShapeSamples(const OpenBodyOptions& options, const SourceData& source,
                                              OpenBodySummary* summary) {
  const int64_t nv = source.num_body_vertices;
  std::vector<int64_t> vertex_mirror(source.mirror.begin(), source.mirror.begin() + nv);
  const auto& joint_mirror_array = SmplMirrorJoints();
  const std::vector<int64_t> joint_mirror(joint_mirror_array.begin(), joint_mirror_array.end());
  MacroTargetLibrary library(absl::StrCat(options.body_dir, "/makehuman/targets/macrodetails"));
  Sampler sampler(options.seed);
  ShapeSamples out;
  out.vertices.resize(options.num_samples, 3 * nv);
  out.joints.resize(options.num_samples, 3 * kSmplNumJoints);
  int64_t accepted = 0;
  const int64_t max_draws = 20 * static_cast<int64_t>(options.num_samples);
  while (accepted < options.num_samples) {
    if (summary->samples_drawn >= max_draws) {
      return absl::FailedPreconditionError(absl::StrCat("open body: only ", accepted, " of ", summary->samples_drawn,
                                                        " bodies had a stature in range; widen stature_m"));
    }
    ++summary->samples_drawn;
    MacroParameters p;
    p.gender = sampler.In(options.gender);
    p.age = sampler.In(options.age);
    p.muscle = sampler.In(options.muscle);
    p.weight = sampler.In(options.weight);
    p.height = sampler.In(options.height);
    p.proportions = sampler.In(options.proportions);
    p.african = sampler.Exponential();  // Dirichlet(1, 1, 1) race mix
    p.asian = sampler.Exponential();
    p.caucasian = sampler.Exponential();
    MP_ASSIGN_OR_RETURN(Positions shaped, library.Apply(p, source.base_vertices));
    shaped *= kMetresPerFileUnit;
    const Joints a_joints = JointsFromCubes(source, shaped);
    const PosedMesh posed = ReposeToTPose(shaped.topRows(nv), a_joints, source.weights);
    double lo = INFINITY, hi = -INFINITY;
    for (int64_t v = 0; v < nv; ++v) lo = std::min(lo, posed.vertices(v, 1)), hi = std::max(hi, posed.vertices(v, 1));
    const double stature = hi - lo;
    if (stature < options.stature_m.lo || stature > options.stature_m.hi) {
      ++summary->samples_rejected;
      continue;
    }
    out.statures.push_back(stature);
    WriteSymmetrized(posed.vertices, vertex_mirror, accepted, &out.vertices);
    WriteSymmetrized(posed.joints, joint_mirror, accepted, &out.joints);
    ++accepted;
  }
  summary->sample_stature_min_m = *std::min_element(out.statures.begin(), out.statures.end());
  summary->sample_stature_max_m = *std::max_element(out.statures.begin(), out.statures.end());
  for (double s : out.statures) summary->sample_stature_mean_m += s / static_cast<double>(out.statures.size());
  return out;
}

// The mesh reduced on the mean body (or kept whole), with the samples and the
// skin weights restricted to its vertices.
struct ReducedShapes {
  ReducedMesh mesh;
  RowMatrix samples;  // [N, 3 * kept]
  Weights weights;    // [kept, 24]
};

absl::StatusOr<ReducedShapes> ReduceOnMeanBody(const OpenBodyOptions& options, const SourceData& source,
                                               RowMatrix samples, const Positions& full_mean_positions,
                                               OpenBodySummary* summary) {
  const int64_t nv = source.num_body_vertices;
  ReducedShapes out;
  summary->full_vertices = nv;
  summary->full_faces = source.body_faces.rows();
  if (options.target_vertices > 0 && options.target_vertices < nv) {
    MP_ASSIGN_OR_RETURN(out.mesh,
                        ReduceMesh(full_mean_positions, source.body_faces, source.mirror, options.target_vertices));
  } else {
    out.mesh.kept.resize(nv);
    for (int64_t v = 0; v < nv; ++v) out.mesh.kept[v] = static_cast<int32_t>(v);
    out.mesh.faces = source.body_faces;
    out.mesh.mirror = source.mirror;
  }
  const int64_t rv = static_cast<int64_t>(out.mesh.kept.size());
  out.samples.resize(samples.rows(), 3 * rv);
  for (int64_t i = 0; i < rv; ++i) out.samples.middleCols<3>(3 * i) = samples.middleCols<3>(3 * out.mesh.kept[i]);
  out.weights.resize(rv, kSmplNumJoints);
  for (int64_t i = 0; i < rv; ++i) out.weights.row(i) = source.weights.row(out.mesh.kept[i]);
  summary->vertices = rv;
  summary->faces = out.mesh.faces.rows();
  summary->boundary_edges = CountBoundaryEdges(out.mesh.faces);
  return out;
}

// PCA of the shapes, its first direction turned so that +beta_1 is taller.
absl::StatusOr<ShapePca> OrientedShapePca(const RowMatrix& samples, int64_t num_betas, OpenBodySummary* summary) {
  MP_ASSIGN_OR_RETURN(ShapePca pca, ComputeShapePca(samples, num_betas));
  for (double v : pca.variance) summary->variance_explained.push_back(v / pca.total_variance);
  RowMatrix line(3, samples.cols());
  for (int k = 0; k < 3; ++k) line.row(k) = pca.mean.transpose() + (2.0 * k - 2.0) * pca.directions.row(0);
  if (Stature(line, 2) < Stature(line, 0)) pca.directions.row(0) *= -1.0;  // +beta_1 = taller
  for (int k = 0; k < 3; ++k) {
    line.row(k) = pca.mean.transpose() + (2.0 * k - 2.0) * pca.directions.row(0);
    summary->stature_beta1_m[k] = Stature(line, k);
  }
  summary->mean_stature_m = summary->stature_beta1_m[1];
  return pca;
}

// The mean body's upper-arm elevation (its joints by the fitted regressor) and
// how far the reduced mesh lies from the full one.
void MeasureMeanBody(const ShapePca& pca, const JointRegressorFit& fit, const SourceData& source,
                     const ReducedMesh& reduced, const Positions& full_mean_positions, uint64_t seed,
                     OpenBodySummary* summary) {
  const int64_t nv = source.num_body_vertices;
  const int64_t rv = static_cast<int64_t>(reduced.kept.size());
  Joints mean_joints;
  const Positions mean_positions = Unflatten(pca.mean);
  const RowMatrix j = fit.regressor * mean_positions;
  for (int64_t r = 0; r < kSmplNumJoints; ++r) mean_joints.row(r) = j.row(r);
  summary->mean_upper_arm_elevation_deg[0] = ElevationDegrees(mean_joints, kLeftShoulder, kLeftElbow);
  summary->mean_upper_arm_elevation_deg[1] = ElevationDegrees(mean_joints, kRightShoulder, kRightElbow);
  if (rv < nv) {
    Positions kept_full(rv, 3);
    for (int64_t i = 0; i < rv; ++i) kept_full.row(i) = full_mean_positions.row(reduced.kept[i]);
    const SurfaceDistance d =
        MeshSurfaceDistance(full_mean_positions, source.body_faces, kept_full, reduced.faces, 60000, seed);
    summary->reduction_chamfer_mm = 1e3 * d.chamfer;
    summary->reduction_max_mm = 1e3 * d.max;
  }
}

}  // namespace

absl::Status OpenBodyOptions::Validate() const {
  if (num_samples < 50) return absl::InvalidArgumentError("OpenBodyOptions.num_samples must be >= 50");
  if (num_betas < 10 || num_betas >= num_samples) {
    return absl::InvalidArgumentError("OpenBodyOptions.num_betas must be in [10, num_samples)");
  }
  for (const auto& [name, r] : {std::pair<const char*, Range>{"gender", gender}, {"age", age}, {"muscle", muscle},
                                {"weight", weight}, {"height", height}, {"proportions", proportions}}) {
    if (!(r.lo >= 0 && r.lo <= r.hi && r.hi <= 1)) {
      return absl::InvalidArgumentError(absl::StrCat("OpenBodyOptions.", name, " must satisfy 0 <= lo <= hi <= 1"));
    }
  }
  if (!(stature_m.lo > 0 && stature_m.lo < stature_m.hi)) {
    return absl::InvalidArgumentError("OpenBodyOptions.stature_m must satisfy 0 < lo < hi");
  }
  if (target_vertices < 0) return absl::InvalidArgumentError("OpenBodyOptions.target_vertices must be >= 0");
  return regressor.Validate();
}

std::string OpenBodySummary::BriefReport() const {
  std::vector<std::string> ve, each;
  double cumulative = 0;
  for (size_t k = 0; k < variance_explained.size() && k < 8; ++k) {
    cumulative += variance_explained[k];
    ve.push_back(absl::StrFormat("%.2f", 100 * cumulative));
    each.push_back(absl::StrFormat("%.3f", 100 * variance_explained[k]));
  }
  return absl::StrCat(
      absl::StrFormat("open body model: %d shape samples (%d drawn, %d rejected for stature), sample stature "
                      "%.3f..%.3f m (mean %.3f)\n",
                      samples_drawn - samples_rejected, samples_drawn, samples_rejected, sample_stature_min_m,
                      sample_stature_max_m, sample_stature_mean_m),
      absl::StrFormat("mesh: %d vertices, %d triangles (full %d / %d), boundary edges %d, reduction Chamfer %.3f mm "
                      "(max %.3f mm)\n",
                      vertices, faces, full_vertices, full_faces, boundary_edges, reduction_chamfer_mm,
                      reduction_max_mm),
      "variance explained, first 8 components (%): ", absl::StrJoin(each, " "), "; cumulative ",
      absl::StrJoin(ve, " "), "\n",
      absl::StrFormat("stature: mean body %.3f m; beta_1 = -2, 0, +2: %.3f %.3f %.3f m\n", mean_stature_m,
                      stature_beta1_m[0], stature_beta1_m[1], stature_beta1_m[2]),
      absl::StrFormat("upper arms: A-pose %.1f deg, T-pose mean body left %.2f right %.2f deg above horizontal\n",
                      a_pose_upper_arm_elevation_deg, mean_upper_arm_elevation_deg[0],
                      mean_upper_arm_elevation_deg[1]),
      absl::StrFormat("source weight asymmetry (before symmetrizing): %.4f\n", source_weight_asymmetry),
      regressor.BriefReport(), "\n", WorstJoints(regressor), "\n", absl::StrFormat("built in %.1f s", seconds));
}

absl::StatusOr<OpenBodyBuild> BuildOpenBodyModel(const OpenBodyOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  const auto start = std::chrono::steady_clock::now();
  OpenBodyBuild build;
  OpenBodySummary& summary = build.summary;
  // 1. The MakeHuman sources.
  MP_ASSIGN_OR_RETURN(SourceData source, LoadSourceData(options.body_dir));
  summary.source_weight_asymmetry = source.source_weight_asymmetry;
  {
    const Joints a_joints = JointsFromCubes(source, source.base_vertices);
    summary.a_pose_upper_arm_elevation_deg = ElevationDegrees(a_joints, kLeftShoulder, kLeftElbow);
  }
  // 2. Shape samples; 3. the reduction on their mean body; 4. PCA; 5. the
  // joint regressor.
  MP_ASSIGN_OR_RETURN(ShapeSamples samples, DrawShapeSamples(options, source, &summary));
  const Positions full_mean_positions = Unflatten(samples.vertices.colwise().mean().transpose());
  MP_ASSIGN_OR_RETURN(ReducedShapes reduced, ReduceOnMeanBody(options, source, std::move(samples.vertices),
                                                              full_mean_positions, &summary));
  MP_ASSIGN_OR_RETURN(const ShapePca pca, OrientedShapePca(reduced.samples, options.num_betas, &summary));
  const auto& mirror_joint = SmplMirrorJoints();
  const std::vector<int64_t> mirror_joint_vec(mirror_joint.begin(), mirror_joint.end());
  MP_ASSIGN_OR_RETURN(JointRegressorFit fit, FitJointRegressor(reduced.samples, samples.joints, reduced.mesh.mirror,
                                                               mirror_joint_vec, options.regressor));
  MeasureMeanBody(pca, fit, source, reduced.mesh, full_mean_positions, options.seed, &summary);

  // The SMPL arrays.
  const int64_t rv = static_cast<int64_t>(reduced.mesh.kept.size());
  absl::Status status = CatchTorchErrors("open body model", [&]() -> absl::Status {
    BodyModelData& data = build.data;
    data.v_template = ToTensor(Unflatten(pca.mean));
    // directions [S, V*3] -> shapedirs [V, 3, S]
    data.shapedirs = ToTensor(pca.directions).t().reshape({rv, 3, options.num_betas}).contiguous();
    data.j_regressor = ToTensor(fit.regressor);
    data.weights = ToTensor(reduced.weights);
    data.faces = at::from_blob(reduced.mesh.faces.data(), {reduced.mesh.faces.rows(), 3}, at::kInt).to(at::kLong);
    data.parents = SmplParents();
    return absl::OkStatus();
  });
  MP_RETURN_IF_ERROR(status);
  fit.regressor.resize(0, 0);
  summary.regressor = fit;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return build;
}

}  // namespace motionprior::body::makehuman
