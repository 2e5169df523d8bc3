// motionprior-corpus-stats: data checks on a corpus before training: per
// modelled joint, the typical and largest frame-to-frame rotation, and how many
// frame steps turn a joint by more than --jump-degrees (a retargeting flip, not
// human motion at 30 fps).
//
//   motionprior-corpus-stats --corpus build/corpus_v2.npz [--jump-degrees 60]
#include <ATen/ATen.h>

#include <CLI/CLI.hpp>
#include <cmath>

#include "core/body/smpl_skeleton.h"
#include "core/geometry/rotations.h"
#include "core/motion/corpus.h"
#include "core/util/process_setup.h"
#include "tools/support/program.h"

int main(int argc, char** argv) {
  CLI::App app{"Per-joint rotation statistics of a corpus (flips, speeds)."};
  std::string corpus_path = "build/corpus_v2.npz";
  double jump_degrees = 60.0;
  app.add_option("--corpus", corpus_path, "corpus file")->capture_default_str();
  app.add_option("--jump-degrees", jump_degrees, "a frame step turning a joint more than this is a jump")
      ->capture_default_str();
  if (std::optional<int> exit = motionprior::program::ParseCommandLine(app, argc, argv)) return *exit;
  motionprior::ConfigureProcess(argc, argv, 2);
  auto corpus = motionprior::motion::LoadCorpus(corpus_path);
  if (!corpus.ok()) return motionprior::program::Fail("motionprior-corpus-stats", corpus.status());
  const int64_t joints = motionprior::body::kNumModelledJoints;
  std::vector<double> sum(joints, 0), max(joints, 0);
  std::vector<int64_t> jumps(joints, 0), clips_with_jumps(joints, 0);
  int64_t steps = 0;
  for (const auto& clip : corpus->clips) {
    const int64_t n = clip.num_frames();
    if (n < 2) continue;
    const at::Tensor r = motionprior::geometry::SixDToMatrix(clip.rotations.to(at::kDouble));  // [T, 20, 3, 3]
    const at::Tensor relative = at::matmul(r.narrow(0, 0, n - 1).transpose(-1, -2), r.narrow(0, 1, n - 1));
    const at::Tensor angle =
        ((relative.diagonal(0, -2, -1).sum(-1) - 1) / 2).clamp(-1, 1).acos() * (180.0 / M_PI);  // [T-1, 20]
    for (int64_t j = 0; j < joints; ++j) {
      const at::Tensor a = angle.select(1, j);
      sum[j] += a.sum().item<double>();
      max[j] = std::max(max[j], a.max().item<double>());
      const int64_t k = (a > jump_degrees).sum().item<int64_t>();
      jumps[j] += k;
      clips_with_jumps[j] += k > 0;
    }
    steps += n - 1;
  }
  const auto& names = motionprior::body::SmplJointNames();
  const auto& modelled = motionprior::body::ModelledJoints();
  printf("%-16s %14s %10s %8s %10s\n", "joint", "mean deg/step", "max deg", "jumps", "clips");
  for (int64_t j = 0; j < joints; ++j) {
    printf("%-16s %14.2f %10.1f %8ld %10ld\n", std::string(names[modelled[j]]).c_str(), sum[j] / steps, max[j],
           static_cast<long>(jumps[j]), static_cast<long>(clips_with_jumps[j]));
  }
  printf("%zu clips, %ld frame steps\n", corpus->clips.size(), static_cast<long>(steps));
  return 0;
}
