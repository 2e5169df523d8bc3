// File: corpus.h
//
// The training corpus: every clip as a BodyMotion plus where it came from and
// its split, in one compressed .npz file that loads in well under a second:
//
//   format     "motionprior-corpus"          version  [1] int64 (kCorpusVersion)
//   meta       JSON string: body model, fps policy, per-clip name, dataset,
//              subject, rig, take, description, source path
//   rotations  [N, 20, 6] float32   translation [N, 3] float32
//   timestamps [N] float32 (seconds, from 0 in each clip)
//   clip_start [C + 1] int64 (clip c is rows clip_start[c] .. clip_start[c+1])
//   betas      [C, S] float32       fps [C] float64     split [C] int64
//
//   MP_ASSIGN_OR_RETURN(Corpus corpus, LoadCorpus("build/corpus_v2.npz"));
//   for (int64_t i : corpus.Indices(Split::kTrain)) Use(corpus.clips[i]);
#ifndef MOTIONPRIOR_CORE_MOTION_CORPUS_H_
#define MOTIONPRIOR_CORE_MOTION_CORPUS_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/motion/body_motion.h"

namespace motionprior::motion {

inline constexpr int64_t kCorpusVersion = 1;

enum class Split : int64_t { kTrain = 0, kValidation = 1, kTest = 2 };
const char* SplitName(Split split);
absl::StatusOr<Split> ParseSplit(absl::string_view name);

struct ClipInfo {
  std::string name;         // e.g. "cmu_daz/60_01"
  std::string dataset;      // "CMU", "HDM05", "AMASS"
  std::string subject;
  std::string rig;
  std::string take;
  std::string description;
  std::string source_path;  // Relative to the manifest's folder.
  Split split = Split::kTrain;
};

struct Corpus {
  std::vector<BodyMotion> clips;
  std::vector<ClipInfo> info;  // Parallel to clips.
  std::string body_model;      // Name of the model the clips were retargeted to.
  std::string body_model_fingerprint;
  double fps = 0.0;            // 0: clips at their native rates.

  // Indices of the clips in `split`.
  std::vector<int64_t> Indices(Split split) const;
  // The clips of `split` (tensors are shared, not copied).
  std::vector<BodyMotion> Clips(Split split) const;
  // The clip named `name` (e.g. "cmu_daz/60_01"); NOT_FOUND naming it otherwise.
  absl::StatusOr<BodyMotion> Clip(const std::string& name) const;
  double Minutes(Split split) const;
  int64_t Frames(Split split) const;
};

struct CorpusWriteOptions {
  // Store the rotations (6D: every component in [-1, 1]) as int16, value x
  // 32767: at most 1.5e-5 of round-off per component (far below a
  // thousandth of a degree) in half the space of float32. LoadCorpus reads
  // either. For a corpus that must travel within a size limit (the GPU
  // training script's working tree: docs/training.md).
  bool quantize_rotations = false;
};

absl::Status WriteCorpus(const Corpus& corpus, const std::string& path, const CorpusWriteOptions& options = {});
absl::StatusOr<Corpus> LoadCorpus(const std::string& path);

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_CORPUS_H_
