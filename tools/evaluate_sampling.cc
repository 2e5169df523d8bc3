// motionprior-evaluate-sampling: how real sampled motions look (issue 14,
// "Measuring realism"; the metrics are core/train/realism.h). On N motions of
// the same duration it compares
//   - real validation windows (the reference every figure is read against),
//   - reconstructions of those windows (Encode, then Decode): what the
//     decoder itself limits,
//   - samples of N(0, I) and of the learned sequence prior, each at every
//     --temperatures value,
// and writes a Markdown table (stdout and --markdown), film strips of two
// motions of each set and a plot of joint heights over time (--images).
//
//   motionprior-evaluate-sampling --threads 1 --markdown docs/eval/sampling.md --images docs/images
//   motionprior-evaluate-sampling --count 16 --temperatures 1.0      # quick look
//
// Sample i of every prior uses the body shape of real window i (the sets then
// differ in motion, not in bodies) and seed --seed + i.
#include <ATen/ATen.h>
#include <torch/torch.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/body/body_model.h"
#include "core/model/joint_rig.h"
#include "core/model/prior_runtime.h"
#include "core/motion/body_motion.h"
#include "core/motion/corpus.h"
#include "core/motion/resample.h"
#include "core/render/plot.h"
#include "core/render/png.h"
#include "core/render/rasterizer.h"
#include "core/train/diagnostics.h"
#include "core/train/realism.h"
#include "core/util/process_setup.h"
#include "core/util/status_macros.h"
#include "tools/support/program.h"

namespace {

namespace mm = motionprior::motion;
namespace mmodel = motionprior::model;
namespace mt = motionprior::train;
namespace render = motionprior::render;

struct Flags {
  std::string checkpoint = "models/prior.ckpt";
  std::string body_model = "models/open_body.npz";
  std::string corpus = "build/corpus_v2.npz";
  std::string sequence_prior = "models/sequence_prior.ckpt";
  int64_t count = 64;
  int64_t reference_windows = 256;
  double duration = 4.0;
  double fps = 30.0;
  std::vector<double> temperatures = {0.7, 1.0};
  uint64_t seed = 1;
  std::string boundaries = "learned";
  int64_t mu_components = 32;
  int strip_frames = 8;
  std::string markdown;
  std::string images = "docs/images";
  int threads = 1;
};

// A set of motions: the body motions (for pictures) and what the metrics take.
struct EvaluatedSet {
  std::vector<mm::BodyMotion> motions;
  mt::MotionSet metrics;
};

void Progress(const std::string& line) {
  std::fprintf(stderr, "%s\n", line.c_str());
  std::fflush(stderr);
}

// [n] float seconds: start, start + 1/fps, ..., start + duration.
at::Tensor RegularTimes(double start, double duration, double fps) {
  const int64_t n = std::llround(duration * fps) + 1;
  return (at::arange(n, at::kDouble) / fps + start).to(at::kFloat);
}

// `count` windows of `duration` seconds of `clips` at exactly `fps` (windows
// as FixedWindows cuts them, those of shorter clips skipped, resampled on a
// regular clock from each window's first frame).
absl::StatusOr<std::vector<mm::BodyMotion>> RegularWindows(const std::vector<mm::BodyMotion>& clips,
                                                           const motionprior::body::BodyModel& body, int64_t count,
                                                           uint64_t seed, double duration, double fps) {
  mt::WindowOptions options;
  // A little longer than asked: the first and last frames inside a window
  // fall up to a frame period within its bounds.
  options.min_seconds = options.max_seconds = duration + 0.1;
  options.frames = int64_t{1} << 20;  // every frame of the window
  std::vector<mm::BodyMotion> out;
  for (int attempt = 0; attempt < 8 && static_cast<int64_t>(out.size()) < count; ++attempt) {
    MP_ASSIGN_OR_RETURN(std::vector<mm::BodyMotion> windows,
                        mt::FixedWindows(clips, body, options, 2 * count, seed + 1000 * attempt));
    for (const mm::BodyMotion& w : windows) {
      if (static_cast<int64_t>(out.size()) == count) break;
      if (w.duration() < duration - 0.5 / fps) continue;
      MP_ASSIGN_OR_RETURN(mm::BodyMotion regular,
                          mm::ResampleAt(w, RegularTimes(w.timestamps[0].item<double>(), duration, fps)));
      regular.fps = fps;
      out.push_back(std::move(regular));
    }
  }
  if (static_cast<int64_t>(out.size()) < count) {
    return absl::FailedPreconditionError(
        absl::StrCat("only ", out.size(), " of ", count, " windows of ", duration, " s found: too few long clips"));
  }
  return out;
}

absl::StatusOr<std::vector<mmodel::Latents>> EncodeAll(const mmodel::MotionPriorRuntime& runtime,
                                                       const std::vector<mm::BodyMotion>& motions) {
  std::vector<mmodel::Latents> out;
  for (size_t begin = 0; begin < motions.size(); begin += 32) {
    std::vector<const mm::BodyMotion*> batch;
    for (size_t i = begin; i < std::min(motions.size(), begin + 32); ++i) batch.push_back(&motions[i]);
    MP_ASSIGN_OR_RETURN(std::vector<mmodel::Latents> latents, runtime.EncodeBatch(batch));
    for (auto& l : latents) out.push_back(std::move(l));
  }
  return out;
}

// [N, m * D]: each motion's mu, flattened.
at::Tensor FlatMu(const std::vector<mmodel::Latents>& latents) {
  std::vector<at::Tensor> rows;
  for (const auto& l : latents) rows.push_back(l.mu.to(at::kDouble).reshape({-1}));
  return at::stack(rows);
}

// The primitive boundaries (seconds from the motion's start) the decoder
// uses for these latents: Delta_i * T for i = 1 .. m - 1 (decoder.h), or
// m equal segments.
std::vector<double> Boundaries(const mmodel::MotionPriorRuntime& runtime, const mmodel::Latents& latents,
                               bool learned) {
  const int64_t m = runtime.num_primitives();
  if (!learned) return mt::EqualSegmentBoundaries(latents.duration, m);
  torch::NoGradGuard no_grad;
  mmodel::MotionPrior prior = runtime.checkpoint().model;  // shares the module; Decode does not modify it
  const mmodel::DecoderOutput out =
      prior->Decode(latents.z.to(at::kFloat).unsqueeze(0), latents.betas.to(at::kFloat).unsqueeze(0),
                    at::full({1}, latents.duration, at::kFloat), at::zeros({1, 1}, at::kFloat));
  const at::Tensor starts = out.starts[0].to(at::kDouble).contiguous();
  std::vector<double> boundaries;
  for (int64_t i = 1; i < m; ++i) boundaries.push_back(starts[i].item<double>() * latents.duration);
  return boundaries;
}

// Joint positions [T, 22, 3] of windows, posed as the runtime poses decoded motions.
std::vector<at::Tensor> WindowJoints(const mmodel::MotionPriorRuntime& runtime,
                                     const std::vector<mm::BodyMotion>& windows) {
  const mmodel::JointRig rig = mmodel::JointRig::FromBodyModel(runtime.body_model());
  std::vector<at::Tensor> joints;
  for (const mm::BodyMotion& w : windows) joints.push_back(rig.PosedJoints(w.betas, w.rotations, w.translation));
  return joints;
}

// Real windows; mu and boundaries from their Encode (`latents`).
EvaluatedSet RealSet(const mmodel::MotionPriorRuntime& runtime, const std::string& label,
                     const std::vector<mm::BodyMotion>& windows, const std::vector<mmodel::Latents>& latents,
                     bool learned_boundaries) {
  EvaluatedSet set;
  set.motions = windows;
  set.metrics.label = label;
  set.metrics.joints = WindowJoints(runtime, windows);
  for (const mmodel::Latents& l : latents) set.metrics.boundaries.push_back(Boundaries(runtime, l, learned_boundaries));
  set.metrics.mu = FlatMu(latents);
  return set;
}

// Decoded latents at `fps` over their span; mu by encoding what was decoded.
absl::StatusOr<EvaluatedSet> DecodedSet(const mmodel::MotionPriorRuntime& runtime, const std::string& label,
                                        const std::vector<mmodel::Latents>& latents, double fps,
                                        bool learned_boundaries) {
  EvaluatedSet set;
  set.metrics.label = label;
  for (const mmodel::Latents& l : latents) {
    MP_ASSIGN_OR_RETURN(mmodel::DecodedMotion decoded,
                        runtime.Decode(l, RegularTimes(l.start_time, l.duration, fps), {.joints = true}));
    decoded.motion.fps = fps;
    set.metrics.joints.push_back(decoded.joints);
    set.metrics.boundaries.push_back(Boundaries(runtime, l, learned_boundaries));
    set.motions.push_back(std::move(decoded.motion));
  }
  MP_ASSIGN_OR_RETURN(std::vector<mmodel::Latents> encoded, EncodeAll(runtime, set.motions));
  set.metrics.mu = FlatMu(encoded);
  return set;
}

// One sample per real window (its body shape), seed + i.
absl::StatusOr<std::vector<mmodel::Latents>> DrawSamples(const mmodel::MotionPriorRuntime& runtime,
                                                         mmodel::SamplePrior prior, double temperature,
                                                         const std::vector<mmodel::Latents>& shapes, uint64_t seed,
                                                         double duration) {
  std::vector<mmodel::Latents> out;
  for (size_t i = 0; i < shapes.size(); ++i) {
    mmodel::SampleOptions options;
    options.count = 1;
    options.duration = duration;
    options.seed = seed + i;
    options.temperature = temperature;
    options.prior = prior;
    options.betas = shapes[i].betas;
    mmodel::SampleReport report;
    MP_ASSIGN_OR_RETURN(std::vector<mmodel::Latents> drawn, runtime.Sample(options, &report));
    if (report.prior != prior) {
      return absl::InternalError(absl::StrCat("asked for the ", mmodel::SamplePriorName(prior), " prior, got ",
                                              mmodel::SamplePriorName(report.prior)));
    }
    out.push_back(std::move(drawn.at(0)));
  }
  return out;
}

// The `count` real windows (indices) with the highest mean joint speed: the
// pictures show these indices of every set (sample i shares window i's body
// shape; its motion is a draw like any other).
std::vector<size_t> MostActive(const EvaluatedSet& real, size_t count) {
  std::vector<std::pair<double, size_t>> speed;
  for (size_t i = 0; i < real.metrics.joints.size(); ++i) {
    const at::Tensor& j = real.metrics.joints[i];
    speed.emplace_back(
        -(j.narrow(0, 1, j.size(0) - 1) - j.narrow(0, 0, j.size(0) - 1)).norm(2, {2}).mean().item<double>(), i);
  }
  std::sort(speed.begin(), speed.end());
  std::vector<size_t> out;
  for (size_t k = 0; k < std::min(count, speed.size()); ++k) out.push_back(speed[k].second);
  return out;
}

constexpr uint8_t kColours[][3] = {{40, 40, 40},  {127, 127, 127}, {31, 119, 180}, {23, 190, 207},
                                   {214, 39, 40}, {255, 127, 14},  {44, 160, 44},  {148, 103, 189}};
constexpr int kNumColours = sizeof(kColours) / sizeof(kColours[0]);

// Front views of `frames` evenly spaced frames of a motion, turned so its
// first frame faces the camera, into `strip` at row `top`.
absl::Status DrawStripRow(const mm::BodyMotion& motion, const at::Tensor& joints,
                          const motionprior::body::BodyModel& body, int frames, const render::RenderOptions& options,
                          int left, int top, render::Image* strip) {
  const at::Tensor faces = body.data().faces.to(at::kLong).contiguous();
  const std::vector<int64_t> face_list(faces.data_ptr<int64_t>(), faces.data_ptr<int64_t>() + faces.numel());
  const double heading = mt::FacingAngle(joints[0]);
  const double c = std::cos(heading), s = std::sin(heading);
  const int64_t betas = std::min<int64_t>(motion.betas.size(0), body.num_betas());
  for (int i = 0; i < frames; ++i) {
    const int64_t frame = frames > 1 ? i * (motion.num_frames() - 1) / (frames - 1) : 0;
    MP_ASSIGN_OR_RETURN(motionprior::body::PosedBody posed,
                        body.Pose(motion.betas.narrow(0, 0, betas).unsqueeze(0).to(at::kFloat),
                                  mm::ModelledToSmplRotations(motion.rotations.narrow(0, frame, 1)).unsqueeze(0),
                                  motion.translation.narrow(0, frame, 1).unsqueeze(0)));
    const at::Tensor v = posed.vertices[0][0].to(at::kDouble).contiguous();
    std::vector<double> vertices(v.data_ptr<double>(), v.data_ptr<double>() + v.numel());
    for (size_t k = 0; k < vertices.size(); k += 3) {  // turn by -heading about Y
      const double x = vertices[k], z = vertices[k + 2];
      vertices[k] = c * x - s * z;
      vertices[k + 2] = s * x + c * z;
    }
    MP_ASSIGN_OR_RETURN(render::Image image, render::RenderMesh(vertices, face_list, render::FrontCamera(), options));
    for (int y = 0; y < image.height; ++y) {
      std::copy(image.rgb.begin() + static_cast<size_t>(y) * image.width * 3,
                image.rgb.begin() + static_cast<size_t>(y + 1) * image.width * 3,
                strip->rgb.begin() + (static_cast<size_t>(top + y) * strip->width + left + i * options.width) * 3);
    }
  }
  return absl::OkStatus();
}

// Motions `shown` of each set, one row each, a band of the set's colour on the left.
absl::Status WriteFilmStrips(const std::string& path, const std::vector<EvaluatedSet>& sets,
                             const std::vector<size_t>& shown, const motionprior::body::BodyModel& body, int frames) {
  render::RenderOptions options;
  options.width = 150;
  options.height = 225;
  constexpr int kBand = 14, kGap = 10;
  render::Image strip;
  strip.width = kBand + options.width * frames;
  const int rows = static_cast<int>(shown.size());
  strip.height = static_cast<int>(sets.size()) * (rows * options.height + kGap);
  strip.rgb.assign(static_cast<size_t>(strip.width) * strip.height * 3, 255);
  for (size_t s = 0; s < sets.size(); ++s) {
    const int top = static_cast<int>(s) * (rows * options.height + kGap);
    for (int y = top; y < top + rows * options.height; ++y) {
      for (int x = 0; x < kBand - 4; ++x) {
        std::copy(kColours[s % kNumColours], kColours[s % kNumColours] + 3,
                  strip.rgb.begin() + (static_cast<size_t>(y) * strip.width + x) * 3);
      }
    }
    for (size_t k = 0; k < shown.size(); ++k) {
      MP_RETURN_IF_ERROR(DrawStripRow(sets[s].motions[shown[k]], sets[s].metrics.joints[shown[k]], body, frames,
                                      options, kBand, top + static_cast<int>(k) * options.height, &strip));
    }
  }
  return render::WritePng(path, strip);
}

// For motion `shown` of each set, the heights of the pelvis, both feet and
// the right wrist over time: one panel per set, two panels a row.
absl::Status WriteTrajectoryPlots(const std::string& path, const std::vector<EvaluatedSet>& sets, size_t shown,
                                  double fps) {
  struct Curve {
    const char* name;
    int64_t joint;
    uint8_t rgb[3];
  };
  const Curve curves[] = {{"pelvis", motionprior::body::kPelvis, {31, 119, 180}},
                          {"left foot", motionprior::body::kLeftFoot, {44, 160, 44}},
                          {"right foot", motionprior::body::kRightFoot, {214, 39, 40}},
                          {"right wrist", motionprior::body::kRightWrist, {255, 127, 14}}};
  render::PlotOptions plot;
  plot.width = 560;
  plot.height = 340;
  plot.x_label = "time (s)";
  plot.y_label = "height (m)";
  const int columns = 2, rows = static_cast<int>((sets.size() + columns - 1) / columns);
  render::Image grid;
  grid.width = columns * plot.width;
  grid.height = rows * plot.height;
  grid.rgb.assign(static_cast<size_t>(grid.width) * grid.height * 3, 255);
  for (size_t s = 0; s < sets.size(); ++s) {
    const at::Tensor joints = sets[s].metrics.joints[shown].to(at::kDouble).contiguous();
    std::vector<render::PlotSeries> series;
    for (const Curve& c : curves) {
      render::PlotSeries line;
      line.label = c.name;
      std::copy(c.rgb, c.rgb + 3, line.rgb);
      for (int64_t t = 0; t < joints.size(0); ++t) {
        line.x.push_back(t / fps);
        line.y.push_back(joints[t][c.joint][1].item<double>());
      }
      series.push_back(std::move(line));
    }
    plot.title = sets[s].metrics.label;
    MP_ASSIGN_OR_RETURN(render::Image panel, render::LinePlot(series, plot));
    const int left = static_cast<int>(s % columns) * plot.width, top = static_cast<int>(s / columns) * plot.height;
    for (int y = 0; y < panel.height; ++y) {
      std::copy(panel.rgb.begin() + static_cast<size_t>(y) * panel.width * 3,
                panel.rgb.begin() + static_cast<size_t>(y + 1) * panel.width * 3,
                grid.rgb.begin() + (static_cast<size_t>(top + y) * grid.width + left) * 3);
    }
  }
  return render::WritePng(path, grid);
}

// Issue 14's goals for each sampled row: FD at most half of N(0, I)'s at the
// same temperature, skating and boundary acceleration within 1.5x of real
// motion's, diversity at least 0.7x.
std::string GoalsTable(const std::vector<mt::RealismSummary>& rows) {
  const mt::RealismSummary& real = rows.front();
  std::map<std::string, const mt::RealismSummary*> by_label;
  for (const auto& r : rows) by_label[r.label] = &r;
  std::string out =
      "| set | FD / N(0,I)'s (goal <= 0.5) | skating / real (<= 1.5) | boundary acceleration / real (<= 1.5) | "
      "diversity / real (>= 0.7) |\n|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    if (&r == &real) continue;
    std::string fd_ratio = "-";
    if (r.label.rfind("learned", 0) == 0) {
      auto gaussian = by_label.find("N(0,I)" + r.label.substr(std::string("learned").size()));
      if (gaussian != by_label.end())
        fd_ratio = absl::StrFormat("%.2f", r.frechet_features / gaussian->second->frechet_features);
    }
    absl::StrAppendFormat(&out, "| %s | %s | %.2f | %.2f | %.2f |\n", r.label, fd_ratio,
                          r.plausibility.foot_skating / real.plausibility.foot_skating,
                          r.coherence.boundary_acceleration / real.coherence.boundary_acceleration,
                          r.diversity / real.diversity);
  }
  return out;
}

namespace program = motionprior::program;
constexpr char kProgram[] = "motionprior-evaluate-sampling";

void AddFlags(CLI::App& app, Flags& f) {
  app.add_option("--checkpoint", f.checkpoint, "motion prior checkpoint")->capture_default_str();
  app.add_option("--body-model", f.body_model, "body model the prior was trained with")->capture_default_str();
  app.add_option("--corpus", f.corpus, "corpus (motionprior-build-corpus)")->capture_default_str();
  app.add_option("--sequence-prior", f.sequence_prior,
                 "learned sequence prior checkpoint (missing: the learned rows are skipped)")
      ->capture_default_str();
  app.add_option("--count", f.count, "motions per set")->capture_default_str();
  app.add_option("--reference-windows", f.reference_windows,
                 "validation windows the Frechet distances are measured against, and as many training windows "
                 "(memorization)")
      ->capture_default_str();
  app.add_option("--duration", f.duration, "seconds per motion")->capture_default_str();
  app.add_option("--fps", f.fps, "frame rate the motions are measured at")->capture_default_str();
  app.add_option("--temperatures", f.temperatures, "sampling temperatures, e.g. 0.7,1.0")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--seed", f.seed, "seed of sample 0 (sample i: seed + i); also picks the windows")
      ->capture_default_str();
  app.add_option("--boundaries", f.boundaries,
                 "primitive boundaries for the coherence figure: learned (the decoder's segmentation of each "
                 "motion's latents) or equal (m equal segments)")
      ->check(CLI::IsMember({"learned", "equal"}))
      ->capture_default_str();
  app.add_option("--mu-components", f.mu_components,
                 "principal components of the real mu the mu Frechet distance is measured on (0: all m x D)")
      ->capture_default_str();
  app.add_option("--strip-frames", f.strip_frames, "frames per film-strip row")->capture_default_str();
  app.add_option("--markdown", f.markdown, "also write the tables here");
  app.add_option("--images", f.images, "folder for the film strips and the trajectory plot")->capture_default_str();
  app.add_option("--threads", f.threads, "libtorch threads")->capture_default_str();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Measures how real sampled motions look against real validation windows (issue 14)."};
  Flags f;
  AddFlags(app, f);
  if (std::optional<int> exit = motionprior::program::ParseCommandLine(app, argc, argv)) return *exit;
  motionprior::ConfigureProcess(argc, argv, f.threads, motionprior::WorkerWait::kActive);
  if (f.count < 2 || f.reference_windows < 2) {
    return program::Fail(kProgram, absl::InvalidArgumentError("--count and --reference-windows must be >= 2"));
  }
  const auto start = std::chrono::steady_clock::now();
  const bool learned_boundaries = f.boundaries == "learned";
  std::vector<std::string> notes;

  // The runtime, with the learned prior when there is one.
  mmodel::RuntimeOptions runtime_options;
  runtime_options.checkpoint = f.checkpoint;
  runtime_options.body_model = f.body_model;
  if (std::filesystem::exists(f.sequence_prior)) {
    runtime_options.sequence_prior = f.sequence_prior;
  } else {
    notes.push_back(absl::StrCat(f.sequence_prior, " not found: no learned-prior rows"));
  }
  auto runtime = mmodel::MotionPriorRuntime::Load(runtime_options);
  if (!runtime.ok() && !runtime_options.sequence_prior.empty()) {
    notes.push_back(
        absl::StrCat("the sequence prior did not load (", runtime.status().message(), "): no learned-prior rows"));
    runtime_options.sequence_prior.clear();
    runtime = mmodel::MotionPriorRuntime::Load(runtime_options);
  }
  if (!runtime.ok()) return program::Fail(kProgram, runtime.status());
  const mmodel::MotionPriorRuntime& rt = **runtime;
  for (const std::string& n : notes) Progress("note: " + n);

  auto corpus = mm::LoadCorpus(f.corpus);
  if (!corpus.ok()) return program::Fail(kProgram, corpus.status());
  if (!corpus->body_model_fingerprint.empty() && corpus->body_model_fingerprint != rt.body_model().fingerprint()) {
    return program::Fail(
        kProgram, absl::FailedPreconditionError(
                      absl::StrCat(f.corpus, " was retargeted to ", corpus->body_model, ", not to ", f.body_model)));
  }
  Progress(absl::StrFormat("cutting %d + %d validation and %d training windows of %g s...", f.count,
                           f.reference_windows, f.reference_windows, f.duration));
  const auto validation = corpus->Clips(mm::Split::kValidation);
  auto real_windows = RegularWindows(validation, rt.body_model(), f.count, f.seed + 1, f.duration, f.fps);
  if (!real_windows.ok()) return program::Fail(kProgram, real_windows.status());
  auto b_windows = RegularWindows(validation, rt.body_model(), f.reference_windows, f.seed, f.duration, f.fps);
  if (!b_windows.ok()) return program::Fail(kProgram, b_windows.status());
  auto a_windows =
      RegularWindows(corpus->Clips(mm::Split::kTrain), rt.body_model(), f.reference_windows, f.seed, f.duration, f.fps);
  if (!a_windows.ok()) return program::Fail(kProgram, a_windows.status());

  Progress("encoding the windows...");
  auto real_latents = EncodeAll(rt, *real_windows);
  if (!real_latents.ok()) return program::Fail(kProgram, real_latents.status());
  auto b_latents = EncodeAll(rt, *b_windows);
  if (!b_latents.ok()) return program::Fail(kProgram, b_latents.status());
  const EvaluatedSet reference_b = RealSet(rt, "validation reference", *b_windows, *b_latents, learned_boundaries);
  const std::vector<at::Tensor> reference_a = WindowJoints(rt, *a_windows);

  mt::RealismOptions options;
  options.fps = f.fps;
  options.mu_frechet.components = f.mu_components;
  auto floor = mt::EstimateFloorHeight(reference_b.metrics.joints, options);
  if (!floor.ok()) return program::Fail(kProgram, floor.status());
  options.floor_height = *floor;
  auto reference = mt::PrepareRealismReference(reference_b.metrics.joints, reference_b.metrics.mu, reference_a,
                                               reference_b.metrics.joints, options);
  if (!reference.ok()) return program::Fail(kProgram, reference.status());

  std::vector<EvaluatedSet> sets;
  sets.push_back(RealSet(rt, "real", *real_windows, *real_latents, learned_boundaries));
  Progress("decoding the reconstructions...");
  auto reconstruction = DecodedSet(rt, "reconstruction", *real_latents, f.fps, learned_boundaries);
  if (!reconstruction.ok()) return program::Fail(kProgram, reconstruction.status());
  sets.push_back(*std::move(reconstruction));
  for (mmodel::SamplePrior prior : {mmodel::SamplePrior::kGaussian, mmodel::SamplePrior::kLearned}) {
    if (prior == mmodel::SamplePrior::kLearned && !rt.has_sequence_prior()) continue;
    for (double temperature : f.temperatures) {
      const std::string label =
          absl::StrFormat("%s T=%g", prior == mmodel::SamplePrior::kGaussian ? "N(0,I)" : "learned", temperature);
      Progress(absl::StrCat("sampling and decoding ", label, "..."));
      auto latents = DrawSamples(rt, prior, temperature, *real_latents, f.seed, f.duration);
      if (!latents.ok()) {
        notes.push_back(absl::StrCat(label, ": sampling failed (", latents.status().message(), "); row skipped"));
        Progress("note: " + notes.back());
        continue;
      }
      auto set = DecodedSet(rt, label, *latents, f.fps, learned_boundaries);
      if (!set.ok()) return program::Fail(kProgram, set.status());
      sets.push_back(*std::move(set));
    }
  }

  std::vector<mt::RealismSummary> rows;
  for (const EvaluatedSet& set : sets) {
    auto summary = mt::EvaluateRealism(set.metrics, *reference, options);
    if (!summary.ok()) return program::Fail(kProgram, summary.status());
    Progress(summary->BriefReport());
    rows.push_back(*std::move(summary));
  }

  std::string markdown = absl::StrFormat(
      "Realism of %d motions of %g s at %g fps per set; reference: %d validation windows (Frechet distances, "
      "\"nearest validation\") and %d training windows (\"nearest train\"); prior %s (%s, step %d); floor for "
      "penetration %.1f mm (median lowest foot joint of the reference); primitive boundaries: %s.\n\n",
      f.count, f.duration, f.fps, f.reference_windows, f.reference_windows, f.checkpoint, rt.metadata().model_version,
      rt.metadata().step, options.floor_height * 1000,
      learned_boundaries ? "the decoder's segmentation of each motion's latents" : "m equal segments");
  markdown += mt::RealismSummary::MarkdownHeader();
  for (const auto& r : rows) markdown += r.MarkdownRow();
  markdown += "\n" + GoalsTable(rows);
  markdown +=
      "\nReading the table: \"real\" is a second draw of validation windows, so its Frechet distances are the "
      "noise floor at this N, and its nearest-validation distance is small because its windows come from the "
      "same clips as the reference. FD encoder mu measures the sets by the prior's own encoder (the model judging "
      "itself), on the reference mu's first principal components. Skating: mean horizontal speed of the ankle and "
      "toe joints while within 5 cm of their lowest height in the motion (contact: the share of such frames); "
      "penetration and floating: mean depth below and height above the floor of the lowest foot joint; velocity "
      "outliers: joint speeds above 10 m/s. Boundary ratio: mean joint acceleration within 2 frames of a "
      "primitive boundary over that elsewhere. Diversity: mean pairwise distance of root-relative poses (mean "
      "per-joint, at matched normalized times); nearest train / validation: mean distance of each motion to its "
      "nearest reference window (memorization shows as train << validation).\n";
  if (!notes.empty()) markdown += "\nNotes: " + absl::StrJoin(notes, "; ") + ".\n";

  std::error_code ec;
  std::filesystem::create_directories(f.images, ec);
  Progress("drawing the film strips and the trajectory plot...");
  const std::string strips = (std::filesystem::path(f.images) / "sampling_film_strips.png").string();
  const std::string plots = (std::filesystem::path(f.images) / "sampling_trajectories.png").string();
  const std::vector<size_t> shown = MostActive(sets.front(), 2);
  if (absl::Status s = WriteFilmStrips(strips, sets, shown, rt.body_model(), f.strip_frames); !s.ok()) {
    return program::Fail(kProgram, s);
  }
  if (absl::Status s = WriteTrajectoryPlots(plots, sets, shown.front(), f.fps); !s.ok()) {
    return program::Fail(kProgram, s);
  }
  std::vector<std::string> order;
  for (const auto& s : sets) order.push_back(s.metrics.label);
  absl::StrAppend(&markdown, "\nPictures: ", strips, " (motions ", absl::StrJoin(shown, " and "),
                  " of each set, the two real windows with the highest mean joint speed and the samples drawn with "
                  "their body shapes; top to bottom: ",
                  absl::StrJoin(order, ", "), "; each turned to face the camera at its first frame) and ", plots,
                  " (joint heights of motion ", shown.front(), " of each set).\n");
  std::printf("%s", markdown.c_str());
  if (!f.markdown.empty()) std::ofstream(f.markdown) << markdown;
  Progress(absl::StrFormat("done in %.0f s",
                           std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()));
  return 0;
}
