// motionprior-sample-clouds: the sparse, noisy point clouds a capture rig
// would see of a known motion, as the input motionprior-complete and
// `motionprior complete` take. The motion (a BodyMotion .npz from
// motionprior-import --npz, or a corpus clip) is posed and skinned with the
// body model at t0 + k / fps and each mesh sampled (area-weighted, Gaussian
// noise), the way the completion evaluation makes its observations.
//
//   motionprior-import walk.bvh --rig cmu_mb --npz walk.npz
//   motionprior-sample-clouds walk.npz --fps 10 --points 1000 --start 2 --duration 4 -o clouds.npz
//   motionprior-sample-clouds --corpus build/corpus_v2.npz --clip hdm05/amc/HDM_mm_01-01_01_120 -o clouds.npz
//
// Exit codes: 0 success, 2 bad input, 3 file or clip not found.
#include <torch/torch.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/body/body_model.h"
#include "core/completion/completion_evaluation.h"
#include "core/io/point_cloud_files.h"
#include "core/motion/body_motion_io.h"
#include "core/motion/corpus.h"
#include "core/motion/resample.h"
#include "tools/support/program.h"

namespace mc = motionprior::completion;
namespace mm = motionprior::motion;

namespace {

namespace program = motionprior::program;
constexpr char kProgram[] = "motionprior-sample-clouds";

absl::StatusOr<mm::BodyMotion> LoadMotion(const std::string& path, const std::string& corpus_path,
                                          const std::string& clip) {
  if (path.empty() == corpus_path.empty()) {
    return absl::InvalidArgumentError("give a BodyMotion .npz or --corpus with --clip");
  }
  if (!path.empty()) return mm::ReadBodyMotionNpz(path);
  absl::StatusOr<mm::Corpus> corpus = mm::LoadCorpus(corpus_path);
  if (!corpus.ok()) return corpus.status();
  absl::StatusOr<mm::BodyMotion> motion = corpus->Clip(clip);
  if (!motion.ok()) return absl::NotFoundError(absl::StrCat(corpus_path, ": ", motion.status().message()));
  return motion;
}

// The frames of `motion` within [start, start + duration] (duration <= 0: to the end).
absl::StatusOr<mm::BodyMotion> Window(const mm::BodyMotion& motion, double start, double duration) {
  const at::Tensor t = motion.timestamps.to(at::kDouble);
  const double t0 = t[0].item<double>() + start;
  const double t1 = duration > 0 ? t0 + duration : t[-1].item<double>();
  std::vector<double> kept;
  for (int64_t f = 0; f < t.size(0); ++f) {
    const double ts = t[f].item<double>();
    if (ts >= t0 - 1e-9 && ts <= t1 + 1e-9) kept.push_back(ts);
  }
  if (kept.size() < 2) {
    return absl::InvalidArgumentError(absl::StrCat("--start ", start, " --duration ", duration, ": fewer than 2 of the ",
                                                   motion.num_frames(), " frames (", motion.duration(),
                                                   " s) fall in the window"));
  }
  return mm::ResampleAt(motion, torch::tensor(kept, torch::kDouble));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("motionprior-sample-clouds: a known motion -> the sparse, noisy point clouds completion takes");
  std::string input, corpus, clip, output, model_path = "models/open_body.npz";
  mc::ObservationCell cell{.points_per_frame = 1000, .input_fps = 10.0};
  double noise = 0.005, start = 0.0, duration = 0.0;
  uint64_t seed = 0;
  app.add_option("input", input, "BodyMotion .npz (motionprior-import --npz)");
  app.add_option("--corpus", corpus, "corpus file instead of an input file");
  app.add_option("--clip", clip, "with --corpus: the clip's name");
  app.add_option("--model", model_path, "body model the motion is skinned with")->capture_default_str();
  app.add_option("--fps", cell.input_fps, "clouds per second")->capture_default_str();
  app.add_option("--points", cell.points_per_frame, "points per cloud")->capture_default_str();
  app.add_option("--noise", noise, "Gaussian noise on every point, metres")->capture_default_str();
  app.add_option("--start", start, "seconds into the motion")->capture_default_str();
  app.add_option("--duration", duration, "seconds of motion (0: to the end)")->capture_default_str();
  app.add_option("--seed", seed, "point sampling seed")->capture_default_str();
  app.add_option("-o,--output", output, "clouds .npz (points [F, P, 3], timestamps [F])")->required();
  if (std::optional<int> exit = motionprior::program::ParseCommandLine(app, argc, argv)) return *exit;
  if (!(cell.input_fps > 0)) return program::Fail(kProgram, absl::InvalidArgumentError("--fps: must be positive"));
  if (cell.points_per_frame < 1) return program::Fail(kProgram, absl::InvalidArgumentError("--points: must be >= 1"));
  if (!(noise >= 0)) return program::Fail(kProgram, absl::InvalidArgumentError("--noise: must be >= 0"));
  if (!(start >= 0) || !(duration >= 0)) {
    return program::Fail(kProgram, absl::InvalidArgumentError("--start, --duration: must be >= 0"));
  }

  absl::StatusOr<mm::BodyMotion> motion = LoadMotion(input, corpus, clip);
  if (!motion.ok()) return program::Fail(kProgram, motion.status());
  absl::StatusOr<motionprior::body::BodyModel> body = motionprior::body::BodyModel::Load(model_path);
  if (!body.ok()) return program::Fail(kProgram, body.status());
  absl::StatusOr<mm::BodyMotion> window = Window(*motion, start, duration);
  if (!window.ok()) return program::Fail(kProgram, window.status());
  absl::StatusOr<mc::PointCloudSequence> clouds = mc::SampleObservations(*body, *window, cell, noise, seed);
  if (!clouds.ok()) return program::Fail(kProgram, clouds.status());

  std::vector<motionprior::io::PointCloudFrame> frames;
  for (size_t f = 0; f < clouds->points.size(); ++f) {
    const at::Tensor p = clouds->points[f].to(at::kFloat).contiguous();
    frames.push_back({clouds->timestamps[f], std::vector<float>(p.data_ptr<float>(), p.data_ptr<float>() + p.numel())});
  }
  if (absl::Status s = motionprior::io::WritePointCloudsNpz(output, frames); !s.ok()) return program::Fail(kProgram, s);
  std::printf("%s: %zu clouds of %lld points (%.2f s at %g fps, noise %g m) -> %s\n", motion->name.c_str(),
              frames.size(), static_cast<long long>(cell.points_per_frame), window->duration(), cell.input_fps, noise,
              output.c_str());
  return 0;
}
