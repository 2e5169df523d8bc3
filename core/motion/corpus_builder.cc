#include "core/motion/corpus_builder.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/body/smpl_skeleton.h"
#include "core/motion/manifest.h"
#include "core/motion/resample.h"
#include "core/util/status_macros.h"

namespace motionprior::motion {
namespace {

// Union-find over subject keys.
class Groups {
 public:
  std::string Find(const std::string& key) {
    auto it = parent_.find(key);
    if (it == parent_.end()) {
      parent_[key] = key;
      return key;
    }
    if (it->second == key) return key;
    const std::string root = Find(it->second);
    parent_[key] = root;
    return root;
  }
  void Join(const std::string& a, const std::string& b) {
    const std::string ra = Find(a), rb = Find(b);
    if (ra != rb) parent_[ra] = rb;
  }

 private:
  std::map<std::string, std::string> parent_;
};

std::string ClipName(const std::string& path) {
  std::string name = path;
  for (const char* ext : {".gz", ".bvh", ".amc", ".npz"}) {
    if (name.size() > strlen(ext) && name.compare(name.size() - strlen(ext), strlen(ext), ext) == 0) {
      name.resize(name.size() - strlen(ext));
    }
  }
  return name;
}

double ClipMinutes(const BodyMotion& m) { return (m.duration() + (m.fps > 0 ? 1.0 / m.fps : 0.0)) / 60.0; }

// The manifest's rows plus one per AMASS file (at most max_clips), and the
// folder relative paths are under.
struct CorpusRows {
  std::vector<ManifestRow> rows;
  std::string data_dir;
};

absl::StatusOr<CorpusRows> CollectRows(const CorpusBuildOptions& options) {
  CorpusRows out;
  out.data_dir = options.data_dir;
  if (!options.manifest_path.empty()) {
    MP_ASSIGN_OR_RETURN(out.rows, ReadManifest(options.manifest_path));
    if (out.data_dir.empty()) out.data_dir = std::filesystem::path(options.manifest_path).parent_path().string();
  }
  for (const std::string& file : options.amass_files) {
    ManifestRow row;
    row.path = std::filesystem::absolute(file).string();
    row.format = "amass";
    row.dataset = "AMASS";
    row.rig = "amass";
    row.subject = std::filesystem::path(file).parent_path().filename().string();
    row.take = std::filesystem::path(file).stem().string();
    out.rows.push_back(std::move(row));
  }
  if (options.max_clips > 0 && static_cast<int64_t>(out.rows.size()) > options.max_clips) {
    out.rows.resize(options.max_clips);
  }
  return out;
}

// Subject-disjoint splits: subjects linked by the manifest (same_take_as) or
// the options are one group, and a group is in validation or test when any of
// its subjects is named there.
class SplitAssigner {
 public:
  // INVALID_ARGUMENT when a validation or test subject is none of the rows'
  // (a typo would otherwise put every clip in training).
  static absl::StatusOr<SplitAssigner> Create(const std::vector<ManifestRow>& rows,
                                              const CorpusBuildOptions& options) {
    std::set<std::string> keys;
    for (const ManifestRow& row : rows) keys.insert(row.SubjectKey());
    for (const auto* list : {&options.validation_subjects, &options.test_subjects}) {
      for (const std::string& subject : *list) {
        if (keys.count(subject)) continue;
        std::vector<std::string> examples(keys.begin(), keys.end());
        if (examples.size() > 5) examples.resize(5);
        return absl::InvalidArgumentError(absl::StrCat(
            list == &options.validation_subjects ? "validation_subjects" : "test_subjects", ": '", subject,
            "' is not a subject of the ", rows.size(), " clips (subjects are DATASET:SUBJECT, e.g. ",
            absl::StrJoin(examples, ", "), ")"));
      }
    }
    return SplitAssigner(rows, options);
  }

  Split SplitOf(const ManifestRow& row) {
    const std::string group = groups_.Find(row.SubjectKey());
    return validation_.count(group) ? Split::kValidation : test_.count(group) ? Split::kTest : Split::kTrain;
  }

 private:
  SplitAssigner(const std::vector<ManifestRow>& rows, const CorpusBuildOptions& options) {
    std::map<std::string, std::string> key_of_path;
    for (const ManifestRow& row : rows) {
      groups_.Find(row.SubjectKey());
      key_of_path[row.path] = row.SubjectKey();
    }
    for (const ManifestRow& row : rows) {
      if (row.same_take_as.empty()) continue;
      // same_take_as may name the file without its .gz.
      for (const std::string& candidate : {row.same_take_as, row.same_take_as + ".gz"}) {
        auto it = key_of_path.find(candidate);
        if (it != key_of_path.end()) groups_.Join(row.SubjectKey(), it->second);
      }
    }
    for (const auto& [a, b] : options.linked_subjects) groups_.Join(a, b);
    for (const std::string& s : options.validation_subjects) validation_.insert(groups_.Find(s));
    for (const std::string& s : options.test_subjects) test_.insert(groups_.Find(s));
  }

  Groups groups_;
  std::set<std::string> validation_, test_;
};

// Adds one imported clip to the build's tables (minutes by split and rig,
// retargeting quality by rig and per clip).
void RecordClip(const ManifestRow& row, Split split, const BodyMotion& motion, const RetargetSummary& retargeted,
                CorpusBuildSummary* sum) {
  sum->source_frames += retargeted.frames;
  const double minutes = ClipMinutes(motion);
  for (auto* table_key : {&sum->by_split[SplitName(split)], &sum->by_rig[row.rig],
                          &sum->by_split_rig[absl::StrCat(SplitName(split), "/", row.rig)]}) {
    table_key->first += 1;
    table_key->second += minutes;
  }
  if (!retargeted.bones.empty()) {
    auto& bones = sum->quality[row.rig];
    for (const BoneError& b : retargeted.bones) {
      auto [it, inserted] = bones.try_emplace(b.name, b);
      if (!inserted) it->second.Merge(b);
    }
    sum->quality_clips[row.rig] += 1;
  }
  sum->clip_quality.push_back({row.path, row.rig, retargeted.frames, retargeted.MeanDegrees(),
                               retargeted.MaxDegrees(), retargeted.translation_scale, retargeted.bone_length_rms,
                               std::nullopt});
  for (const std::string& warning : retargeted.warnings) sum->warnings.emplace_back(row.path, warning);
}

// The assessed clips' retargeting quality (retarget_quality.h) summed over
// the corpus, for the build's report.
void AppendAssessedTotals(const std::vector<ClipQuality>& clips, std::string* out) {
  int64_t assessed = 0, jumps = 0, jumps_in_source = 0, jump_clips = 0, limit_frames = 0, floor_frames = 0;
  int64_t floor_clips = 0, contacts = 0, frames = 0;
  double source_speed = 0.0, result_speed = 0.0;
  std::map<std::string, int64_t> limit_frames_by_joint;
  for (const ClipQuality& c : clips) {
    if (!c.assessed) continue;
    const RetargetQuality& q = *c.assessed;
    assessed += 1;
    frames += q.frames;
    jumps += q.jump_count;
    jumps_in_source += q.jumps_in_source;
    jump_clips += q.jump_count > 0 ? 1 : 0;
    for (const JointLimitViolation& v : q.limits) {
      limit_frames += v.frames;
      limit_frames_by_joint[absl::StrCat(body::SmplJointNames()[v.joint], " ", v.what)] += v.frames;
    }
    floor_frames += q.penetration_frames;
    floor_clips += q.penetration_frames > 0 ? 1 : 0;
    contacts += q.contact_foot_frames;
    source_speed += q.source_contact_speed * static_cast<double>(q.contact_foot_frames);
    result_speed += q.result_contact_speed * static_cast<double>(q.contact_foot_frames);
  }
  if (assessed == 0) return;
  absl::StrAppendFormat(out, "assessed %d clips (%d source frames):\n", assessed, frames);
  absl::StrAppendFormat(out, "  rotation jumps: %d in %d clips (%d in the source, %d made by the retargeting)\n", jumps,
                        jump_clips, jumps_in_source, jumps - jumps_in_source);
  absl::StrAppendFormat(out, "  joint-limit frames: %d%s\n", limit_frames, limit_frames > 0 ? ":" : "");
  for (const auto& [what, n] : limit_frames_by_joint) absl::StrAppendFormat(out, "    %-32s %d\n", what, n);
  absl::StrAppendFormat(out, "  below the floor: %d frames in %d clips\n", floor_frames, floor_clips);
  if (contacts > 0) {
    absl::StrAppendFormat(out, "  foot contacts: %d foot-frames, speed %.3f m/s in the source (scaled), %.3f in the result\n",
                          contacts, source_speed / contacts, result_speed / contacts);
  }
}

}  // namespace

absl::Status CorpusBuildOptions::Validate() const {
  if (manifest_path.empty() && amass_files.empty()) {
    return absl::InvalidArgumentError("CorpusBuildOptions: give a manifest or AMASS files");
  }
  if (!(fps >= 0)) return absl::InvalidArgumentError("CorpusBuildOptions.fps must be >= 0");
  if (max_clips < 0) return absl::InvalidArgumentError("CorpusBuildOptions.max_clips must be >= 0");
  MP_RETURN_IF_ERROR(retarget.Validate());
  return amass.Validate();
}

std::string CorpusBuildSummary::QualityReport() const {
  std::string out = absl::StrFormat("%-16s %6s %10s %10s %14s %14s\n", "rig", "clips", "mean deg", "max deg",
                                    "struct. mean", "struct. max");
  for (const auto& [rig, bones] : quality) {
    double sum = 0, max = 0, s_sum = 0, s_max = 0;
    int64_t count = 0, s_count = 0;
    for (const auto& [name, b] : bones) {
      if (b.structural) {
        s_sum += b.sum_degrees;
        s_count += b.count;
        s_max = std::max(s_max, b.max_degrees);
      } else {
        sum += b.sum_degrees;
        count += b.count;
        max = std::max(max, b.max_degrees);
      }
    }
    const auto clips = quality_clips.find(rig);
    absl::StrAppendFormat(&out, "%-16s %6d %10.5f %10.5f %14.2f %14.2f\n", rig,
                          clips == quality_clips.end() ? 0 : clips->second, count ? sum / count : 0.0, max,
                          s_count ? s_sum / s_count : 0.0, s_max);
  }
  return out;
}

std::string CorpusBuildSummary::QualityCsv() const {
  const bool any_assessed =
      std::any_of(clip_quality.begin(), clip_quality.end(), [](const ClipQuality& q) { return q.assessed; });
  std::string out = "path,rig,frames,mean_deg,max_deg,translation_scale,bone_length_rms_m";
  if (any_assessed) {
    absl::StrAppend(&out,
                    ",contact_foot_frames,source_contact_speed_m_s,result_contact_speed_m_s,contact_sole_height_m,"
                    "penetration_frames,max_penetration_m,limit_frames,jumps,jumps_in_source");
  }
  absl::StrAppend(&out, "\n");
  for (const ClipQuality& q : clip_quality) {
    absl::StrAppendFormat(&out, "%s,%s,%d,%.6f,%.6f,%.5f,%.5f", q.path, q.rig, q.frames, q.mean_degrees,
                          q.max_degrees, q.translation_scale, q.bone_length_rms);
    if (q.assessed) {
      const RetargetQuality& a = *q.assessed;
      int64_t limit_frames = 0;
      for (const JointLimitViolation& v : a.limits) limit_frames += v.frames;
      absl::StrAppendFormat(&out, ",%d,%.4f,%.4f,%.4f,%d,%.4f,%d,%d,%d", a.contact_foot_frames,
                            a.source_contact_speed, a.result_contact_speed, a.contact_sole_height,
                            a.penetration_frames, a.max_penetration, limit_frames, a.jump_count, a.jumps_in_source);
    } else if (any_assessed) {
      absl::StrAppend(&out, ",,,,,,,,,");
    }
    absl::StrAppend(&out, "\n");
  }
  return out;
}

std::string CorpusBuildSummary::BriefReport() const {
  std::string out = absl::StrFormat("%d manifest rows, %d source frames, %.1f s\n", rows, source_frames, seconds);
  absl::StrAppend(&out, "by split:\n");
  for (const auto& [k, v] : by_split)
    absl::StrAppendFormat(&out, "  %-28s %5d clips %8.2f min\n", k, v.first, v.second);
  absl::StrAppend(&out, "by rig:\n");
  for (const auto& [k, v] : by_rig) absl::StrAppendFormat(&out, "  %-28s %5d clips %8.2f min\n", k, v.first, v.second);
  absl::StrAppend(&out, "by split/rig:\n");
  for (const auto& [k, v] : by_split_rig) {
    absl::StrAppendFormat(&out, "  %-28s %5d clips %8.2f min\n", k, v.first, v.second);
  }
  absl::StrAppend(&out, "retargeting (bone direction error, degrees; structural = rigid pelvis/chest offsets):\n",
                  QualityReport());
  absl::StrAppendFormat(&out, "retargeting warnings: %d\n", warnings.size());
  constexpr size_t kWarningsShown = 10;
  for (size_t i = 0; i < warnings.size() && i < kWarningsShown; ++i) {
    absl::StrAppend(&out, "  ", warnings[i].first, ": ", warnings[i].second, "\n");
  }
  if (warnings.size() > kWarningsShown) absl::StrAppendFormat(&out, "  and %d more\n", warnings.size() - kWarningsShown);
  AppendAssessedTotals(clip_quality, &out);
  absl::StrAppendFormat(&out, "skipped: %d\n", skipped.size());
  // One line per distinct reason (one missing joint map skips every file of
  // its rig for the same reason), with the first file and how many more.
  std::vector<std::string> reasons;
  std::map<std::string, std::pair<std::string, int64_t>> first_and_count;
  for (const SkippedClip& s : skipped) {
    auto [it, inserted] = first_and_count.try_emplace(s.reason, s.path, 0);
    if (inserted) reasons.push_back(s.reason);
    ++it->second.second;
  }
  for (const std::string& reason : reasons) {
    const auto& [first, count] = first_and_count[reason];
    if (count == 1) {
      absl::StrAppend(&out, "  ", first, ": ", reason, "\n");
    } else {
      absl::StrAppendFormat(&out, "  %s and %d more files: %s\n", first, count - 1, reason);
    }
  }
  return out;
}

absl::StatusOr<Corpus> BuildCorpus(const CorpusBuildOptions& options, const body::BodyModel& model,
                                   CorpusBuildSummary* summary, const CorpusProgress& progress) {
  MP_RETURN_IF_ERROR(options.Validate());
  const auto start_time = std::chrono::steady_clock::now();
  CorpusBuildSummary local_summary;
  CorpusBuildSummary& sum = summary != nullptr ? *summary : local_summary;
  sum = CorpusBuildSummary{};
  MP_ASSIGN_OR_RETURN(const CorpusRows collected, CollectRows(options));
  const std::vector<ManifestRow>& rows = collected.rows;
  sum.rows = static_cast<int64_t>(rows.size());
  MP_ASSIGN_OR_RETURN(SplitAssigner splits, SplitAssigner::Create(rows, options));

  MP_ASSIGN_OR_RETURN(JointMapLibrary maps, JointMapLibrary::Load(options.joint_map_dir));
  MP_ASSIGN_OR_RETURN(RetargetTarget target, RetargetTarget::FromBodyModel(model));
  ClipImporter importer(&maps, &target, options.retarget, options.amass);

  Corpus corpus;
  corpus.body_model = model.name();
  corpus.body_model_fingerprint = model.fingerprint();
  corpus.fps = options.fps;
  for (size_t i = 0; i < rows.size(); ++i) {
    const ManifestRow& row = rows[i];
    if (progress) progress(static_cast<int64_t>(i), static_cast<int64_t>(rows.size()), row.path);
    ClipRequest request;
    request.path = std::filesystem::path(row.path).is_absolute() ? row.path : collected.data_dir + "/" + row.path;
    auto format = ParseMotionFormat(row.format);
    if (!format.ok()) {
      sum.skipped.push_back({row.path, std::string(format.status().message())});
      continue;
    }
    request.format = *format;
    request.rig = row.rig;
    request.fps = row.fps;
    RetargetSummary retarget_summary;
    RetargetTrace trace;
    absl::StatusOr<BodyMotion> motion =
        importer.Import(request, &retarget_summary, options.assess_quality ? &trace : nullptr);
    std::optional<RetargetQuality> assessed;
    if (motion.ok() && !trace.positions.empty()) {
      absl::StatusOr<RetargetQuality> quality = AssessRetargetQuality(trace, *motion, model);
      if (!quality.ok()) {
        sum.skipped.push_back({row.path, std::string(quality.status().message())});
        continue;
      }
      assessed = *std::move(quality);
    }
    if (motion.ok() && options.fps > 0) {
      const std::string name = motion->name;
      motion = ResampleToFps(*motion, options.fps);
      if (motion.ok()) motion->name = name;
    }
    if (!motion.ok()) {
      sum.skipped.push_back({row.path, std::string(motion.status().message())});
      continue;
    }
    ClipInfo info;
    info.name = ClipName(row.path);
    motion->name = info.name;
    info.dataset = row.dataset;
    info.subject = row.subject;
    info.rig = row.rig;
    info.take = row.take;
    info.description = row.description;
    info.source_path = row.path;
    info.split = splits.SplitOf(row);
    RecordClip(row, info.split, *motion, retarget_summary, &sum);
    sum.clip_quality.back().assessed = std::move(assessed);
    corpus.clips.push_back(*std::move(motion));
    corpus.info.push_back(std::move(info));
  }
  if (progress) progress(static_cast<int64_t>(rows.size()), static_cast<int64_t>(rows.size()), "");
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  if (corpus.clips.empty()) {
    return absl::FailedPreconditionError(
        absl::StrCat("no clip could be imported (", sum.skipped.size(),
                     " skipped; first: ", sum.skipped.empty() ? "" : sum.skipped[0].reason, ")"));
  }
  return corpus;
}

}  // namespace motionprior::motion
