// File: corpus_builder.h
//
// Builds a Corpus from a manifest (manifest.h): imports and retargets every
// row, resamples to a common rate, assigns splits by subject and writes
// nothing itself (WriteCorpus does). A row that fails is skipped and listed
// with its reason; the rest of the corpus still builds.
//
// Splits: subjects are keyed "dataset:subject". Subjects joined by a
// same_take_as row (the same recording in another rig) or listed together in
// `linked_subjects` (e.g. the two salsa partners CMU:60 and CMU:61) form one
// group, and a group goes whole to one split: validation if it holds a
// validation subject, test if it holds a test subject, else train.
#ifndef MOTIONPRIOR_CORE_MOTION_CORPUS_BUILDER_H_
#define MOTIONPRIOR_CORE_MOTION_CORPUS_BUILDER_H_

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/motion/clip_importer.h"
#include "core/motion/corpus.h"
#include "core/motion/joint_map.h"
#include "core/motion/retarget.h"
#include "core/motion/retarget_quality.h"

namespace motionprior::motion {

struct CorpusBuildOptions {
  // The manifest CSV (../shared/data/mocap/manifest.csv).
  std::string manifest_path;
  // Folder the manifest's paths are relative to; empty: the manifest's folder.
  std::string data_dir;
  // Joint maps folder.
  std::string joint_map_dir = DefaultJointMapDir();
  // Common frame rate of the corpus (SLERP resampling); 0 keeps native rates.
  double fps = 30.0;
  // Subject keys ("dataset:subject") held out for validation / test. Corpus
  // v2 (docs/motion_data.md): one HDM05 actor (all 11 action classes), CMU 05
  // (dance), 02 (washing, punching, running, jumping), 08 (walks) and two
  // ReActIdle people: six subjects, every kind of action the corpus has.
  std::vector<std::string> validation_subjects = {"HDM05:mm", "CMU:05",        "CMU:02",
                                                  "CMU:08",   "ReActIdle:014", "ReActIdle:015"};
  std::vector<std::string> test_subjects = {};
  // Subject keys that must share a split ("CMU:60" with "CMU:61": one salsa take).
  std::vector<std::pair<std::string, std::string>> linked_subjects = {{"CMU:60", "CMU:61"}};
  // Extra AMASS .npz files, added as rig "amass" (subject: their folder name).
  std::vector<std::string> amass_files;
  // Import at most this many rows (0: all); for quick trials.
  int64_t max_clips = 0;
  RetargetOptions retarget;
  AmassImportOptions amass;
  // Judge every retargeted clip (retarget_quality.h: feet, joint limits,
  // rotation jumps) into ClipQuality::assessed. Skins every source frame:
  // minutes for the whole manifest, so off unless asked for.
  bool assess_quality = false;

  absl::Status Validate() const;
};

struct SkippedClip {
  std::string path;
  std::string reason;
};

// One clip's retargeting quality (non-structural bones), degrees.
struct ClipQuality {
  std::string path;
  std::string rig;
  int64_t frames = 0;
  double mean_degrees = 0.0;
  double max_degrees = 0.0;
  double translation_scale = 1.0;
  double bone_length_rms = 0.0;  // metres, after the beta fit
  // With CorpusBuildOptions::assess_quality (retargeted clips only).
  std::optional<RetargetQuality> assessed;
};

struct CorpusBuildSummary {
  int64_t rows = 0;
  std::vector<SkippedClip> skipped;
  // Clips and minutes by split name, by rig, and by "split/rig".
  std::map<std::string, std::pair<int64_t, double>> by_split, by_rig, by_split_rig;
  // Retargeting quality by rig: bone errors merged over the rig's clips.
  std::map<std::string, std::map<std::string, BoneError>> quality;
  std::map<std::string, int64_t> quality_clips;
  std::vector<ClipQuality> clip_quality;  // Every imported clip, in manifest order.
  // The retargeting warnings of imported clips (RetargetSummary::warnings),
  // as (clip path, warning): a wrong unit or a swapped map.
  std::vector<std::pair<std::string, std::string>> warnings;
  double seconds = 0.0;
  int64_t source_frames = 0;
  std::string BriefReport() const;
  // "rig: mean X deg, max Y deg" over non-structural bones.
  std::string QualityReport() const;
  // clip_quality as CSV (header: path,rig,frames,mean_deg,max_deg,translation_scale,bone_length_rms_m, then
  // with assessed clips contact_foot_frames,source_contact_speed_m_s,result_contact_speed_m_s,
  // contact_sole_height_m,penetration_frames,max_penetration_m,limit_frames,jumps,jumps_in_source; empty cells
  // for a clip not assessed).
  std::string QualityCsv() const;
};

using CorpusProgress = std::function<void(int64_t done, int64_t total, const std::string& current)>;

absl::StatusOr<Corpus> BuildCorpus(const CorpusBuildOptions& options, const body::BodyModel& model,
                                   CorpusBuildSummary* summary, const CorpusProgress& progress = nullptr);

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_CORPUS_BUILDER_H_
