// File: macro_shape.h
//
// MakeHuman's macro modifiers as data (mpfb2/macro.json, MakeHuman's
// macrodetails targets): a body is base + sum_t w_t * target_t, where each
// target's weight is the product of its factors' weights. A factor value x in
// [0, 1] blends its two nearest anchors linearly:
//   gender  female 0 -> male 1
//   age     baby 0, child 0.1875, young 0.5, old 1
//   muscle  min 0, average 0.5, max 1 (weight likewise)
//   height  min below 0.5, max above 0.5 (one-sided; 0.5 = no target)
//   proportions  uncommon below 0.5, ideal above 0.5 (one-sided)
// Race weights are normalized to sum to 1. Combinations used here:
//   {race}-{gender}-{age}, universal-{gender}-{age}-{muscle}-{weight},
//   height/{gender}-{age}-{muscle}-{weight}-{min,max}height,
//   proportions/{gender}-{age}-{muscle}-{weight}-{uncommon,ideal}proportions.
#ifndef MOTIONPRIOR_CORE_BODY_MAKEHUMAN_MACRO_SHAPE_H_
#define MOTIONPRIOR_CORE_BODY_MAKEHUMAN_MACRO_SHAPE_H_

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/body/makehuman/formats.h"

namespace motionprior::body::makehuman {

struct MacroParameters {
  double gender = 0.5;       // 0 female .. 1 male.
  double age = 0.5;          // 0 baby, 0.1875 child, 0.5 young adult (25 y), 1 old (90 y).
  double muscle = 0.5;       // 0 .. 1.
  double weight = 0.5;       // 0 .. 1.
  double height = 0.5;       // 0 .. 1; 0.5 adds no height target.
  double proportions = 0.5;  // 0 uncommon .. 1 ideal; 0.5 adds none.
  double african = 1.0 / 3;  // race mix, normalized to sum 1.
  double asian = 1.0 / 3;
  double caucasian = 1.0 / 3;
};

// The macrodetails targets (paths relative to targets/macrodetails/, with
// the .target.gz suffix) and their weights for `p`; weights below 1e-12 are
// dropped. InvalidArgument when a value is outside [0, 1] or the race mix is
// not positive.
absl::StatusOr<std::vector<std::pair<std::string, double>>> MacroTargetWeights(const MacroParameters& p);

// Loads macrodetails targets on demand and keeps them.
class MacroTargetLibrary {
 public:
  // `macrodetails_dir`: .../makehuman/targets/macrodetails.
  explicit MacroTargetLibrary(std::string macrodetails_dir) : dir_(std::move(macrodetails_dir)) {}

  // base + sum_t w_t target_t for `p`, in file units. Target vertex ids must
  // be < base.rows().
  absl::StatusOr<Positions> Apply(const MacroParameters& p, const Positions& base);

  int64_t num_loaded() const { return static_cast<int64_t>(targets_.size()); }

 private:
  absl::StatusOr<const Target*> Get(const std::string& relative_path);

  std::string dir_;
  std::map<std::string, Target> targets_;
};

}  // namespace motionprior::body::makehuman

#endif  // MOTIONPRIOR_CORE_BODY_MAKEHUMAN_MACRO_SHAPE_H_
