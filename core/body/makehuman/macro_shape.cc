#include "core/body/makehuman/macro_shape.h"

#include <array>

#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"

namespace motionprior::body::makehuman {
namespace {

using Factor = std::vector<std::pair<std::string, double>>;  // (name, weight); name "" = no target.

// Linear blend between the two anchors around x.
Factor Blend(double x, const std::vector<std::pair<std::string, double>>& anchors) {
  for (size_t i = 0; i + 1 < anchors.size(); ++i) {
    const double lo = anchors[i].second, hi = anchors[i + 1].second;
    if (x <= hi || i + 2 == anchors.size()) {
      const double t = (x - lo) / (hi - lo);
      return {{anchors[i].first, 1.0 - t}, {anchors[i + 1].first, t}};
    }
  }
  return {};
}

absl::Status CheckUnit(double x, absl::string_view name) {
  if (!(x >= 0.0 && x <= 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("macro parameter ", name, " = ", x, " is outside [0, 1]"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::vector<std::pair<std::string, double>>> MacroTargetWeights(const MacroParameters& p) {
  MP_RETURN_IF_ERROR(CheckUnit(p.gender, "gender"));
  MP_RETURN_IF_ERROR(CheckUnit(p.age, "age"));
  MP_RETURN_IF_ERROR(CheckUnit(p.muscle, "muscle"));
  MP_RETURN_IF_ERROR(CheckUnit(p.weight, "weight"));
  MP_RETURN_IF_ERROR(CheckUnit(p.height, "height"));
  MP_RETURN_IF_ERROR(CheckUnit(p.proportions, "proportions"));
  const double race_sum = p.african + p.asian + p.caucasian;
  if (!(p.african >= 0 && p.asian >= 0 && p.caucasian >= 0 && race_sum > 0)) {
    return absl::InvalidArgumentError("macro race weights must be non-negative with a positive sum");
  }
  const Factor gender = Blend(p.gender, {{"female", 0.0}, {"male", 1.0}});
  const Factor age = Blend(p.age, {{"baby", 0.0}, {"child", 0.1875}, {"young", 0.5}, {"old", 1.0}});
  const Factor muscle = Blend(p.muscle, {{"minmuscle", 0.0}, {"averagemuscle", 0.5}, {"maxmuscle", 1.0}});
  const Factor weight = Blend(p.weight, {{"minweight", 0.0}, {"averageweight", 0.5}, {"maxweight", 1.0}});
  const Factor height = Blend(p.height, {{"minheight", 0.0}, {"", 0.5}, {"maxheight", 1.0}});
  const Factor proportions =
      Blend(p.proportions, {{"uncommonproportions", 0.0}, {"", 0.5}, {"idealproportions", 1.0}});
  const Factor race = {{"african", p.african / race_sum}, {"asian", p.asian / race_sum},
                       {"caucasian", p.caucasian / race_sum}};

  std::vector<std::pair<std::string, double>> out;
  auto add = [&out](std::string path, double w) {
    if (w > 1e-12) out.push_back({std::move(path), w});
  };
  for (const auto& [g, wg] : gender) {
    for (const auto& [a, wa] : age) {
      for (const auto& [r, wr] : race) add(absl::StrCat(r, "-", g, "-", a, ".target.gz"), wr * wg * wa);
      for (const auto& [m, wm] : muscle) {
        for (const auto& [w, ww] : weight) {
          const std::string stem = absl::StrCat(g, "-", a, "-", m, "-", w);
          const double base = wg * wa * wm * ww;
          add(absl::StrCat("universal-", stem, ".target.gz"), base);
          for (const auto& [h, wh] : height) {
            if (!h.empty()) add(absl::StrCat("height/", stem, "-", h, ".target.gz"), base * wh);
          }
          for (const auto& [q, wq] : proportions) {
            if (!q.empty()) add(absl::StrCat("proportions/", stem, "-", q, ".target.gz"), base * wq);
          }
        }
      }
    }
  }
  return out;
}

absl::StatusOr<const Target*> MacroTargetLibrary::Get(const std::string& relative_path) {
  auto it = targets_.find(relative_path);
  if (it == targets_.end()) {
    MP_ASSIGN_OR_RETURN(Target target, ReadTarget(absl::StrCat(dir_, "/", relative_path)));
    it = targets_.emplace(relative_path, std::move(target)).first;
  }
  return &it->second;
}

absl::StatusOr<Positions> MacroTargetLibrary::Apply(const MacroParameters& p, const Positions& base) {
  MP_ASSIGN_OR_RETURN(auto weights, MacroTargetWeights(p));
  Positions out = base;
  for (const auto& [path, w] : weights) {
    MP_ASSIGN_OR_RETURN(const Target* target, Get(path));
    for (size_t i = 0; i < target->vertex.size(); ++i) {
      const int32_t v = target->vertex[i];
      if (v >= base.rows()) {
        return absl::InvalidArgumentError(
            absl::StrCat(dir_, "/", path, ": vertex ", v, " is outside the base mesh (", base.rows(), " vertices)"));
      }
      out.row(v) += w * target->offset.row(static_cast<int64_t>(i));
    }
  }
  return out;
}

}  // namespace motionprior::body::makehuman
