#include "core/motion/motion_import.h"

#include <filesystem>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/motion/bvh_import.h"
#include "core/util/status_macros.h"

namespace motionprior::motion {

absl::StatusOr<MotionFormat> ParseMotionFormat(absl::string_view name) {
  const std::string n = absl::AsciiStrToLower(name);
  if (n.empty() || n == "auto") return MotionFormat::kAuto;
  if (n == "bvh") return MotionFormat::kBvh;
  if (n == "amc" || n == "asf") return MotionFormat::kAmc;
  if (n == "npz" || n == "amass") return MotionFormat::kAmass;
  return absl::InvalidArgumentError(absl::StrCat("unknown motion format '", name, "' (bvh, amc, amass)"));
}

MotionFormat FormatFromPath(const std::string& path) {
  std::string p = absl::AsciiStrToLower(path);
  if (absl::EndsWith(p, ".gz")) p.resize(p.size() - 3);
  if (absl::EndsWith(p, ".bvh")) return MotionFormat::kBvh;
  if (absl::EndsWith(p, ".amc")) return MotionFormat::kAmc;
  if (absl::EndsWith(p, ".npz")) return MotionFormat::kAmass;
  return MotionFormat::kAuto;
}

absl::StatusOr<std::string> FindAsfForAmc(const std::string& amc_path) {
  namespace fs = std::filesystem;
  const fs::path amc(amc_path);
  const std::string stem = absl::AsciiStrToLower(amc.filename().string());
  std::string best;
  size_t best_length = 0;
  for (const fs::path& dir : {amc.parent_path(), amc.parent_path().parent_path() / "asf"}) {
    std::error_code error;
    if (!fs::is_directory(dir, error)) continue;
    for (const auto& entry : fs::directory_iterator(dir, error)) {
      const std::string ext = absl::AsciiStrToLower(entry.path().extension().string());
      if (ext != ".asf") continue;
      const std::string asf_stem = absl::AsciiStrToLower(entry.path().stem().string());
      if (absl::StartsWith(stem, asf_stem) && asf_stem.size() > best_length) {
        best = entry.path().string();
        best_length = asf_stem.size();
      }
    }
  }
  if (best.empty()) {
    return absl::NotFoundError(absl::StrCat(amc_path, ": no .asf skeleton whose name starts the AMC's name in ",
                                            amc.parent_path().string(), " or ../asf (pass the ASF explicitly)"));
  }
  return best;
}

absl::StatusOr<SkeletonMotion> SkeletonMotionReader::Read(const std::string& path, MotionFormat format,
                                                          const std::string& asf_path, double fps) {
  if (format == MotionFormat::kAuto) format = FormatFromPath(path);
  switch (format) {
    case MotionFormat::kBvh: {
      MP_ASSIGN_OR_RETURN(SkeletonMotion motion, ReadBvh(path));
      if (fps > 0) motion.fps = fps;
      return motion;
    }
    case MotionFormat::kAmc: {
      std::string asf = asf_path;
      if (asf.empty()) {
        MP_ASSIGN_OR_RETURN(asf, FindAsfForAmc(path));
      }
      auto it = asf_cache_.find(asf);
      if (it == asf_cache_.end()) {
        MP_ASSIGN_OR_RETURN(AsfSkeleton skeleton, ReadAsf(asf));
        it = asf_cache_.emplace(asf, std::make_shared<const AsfSkeleton>(std::move(skeleton))).first;
      }
      return ReadAmc(path, *it->second, fps > 0 ? fps : 120.0);
    }
    case MotionFormat::kAmass:
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": AMASS .npz files hold SMPL-H poses, not a skeleton: use ReadAmass (amass_import.h)"));
    case MotionFormat::kAuto:
      break;
  }
  return absl::InvalidArgumentError(absl::StrCat(path, ": unknown motion format (expected .bvh, .amc or .npz, "
                                                 "optionally .gz)"));
}

}  // namespace motionprior::motion
