// File: manifest.h
//
// A motion manifest: a CSV file (RFC 4180 quoting) with a header row and one
// row per clip. Columns the corpus builder uses (others are kept and ignored):
//   path          file, relative to the manifest's folder (required)
//   rig           joint map name (required)
//   subject       performer id (required; splits are by subject)
//   format        bvh / amc / amass (default: from the file name)
//   dataset       e.g. CMU, HDM05 (subjects are keyed "dataset:subject")
//   take, description
//   fps           the true frame rate; overrides the file's header when > 0
//   same_take_as  path of the same recording in another rig (same split)
#ifndef MOTIONPRIOR_CORE_MOTION_MANIFEST_H_
#define MOTIONPRIOR_CORE_MOTION_MANIFEST_H_

#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace motionprior::motion {

struct ManifestRow {
  int64_t line = 0;  // 1-based line of the row in the file.
  std::string path, format, dataset, rig, subject, take, description, same_take_as;
  double fps = 0.0;
  std::map<std::string, std::string> fields;  // Every column by header name.
  // "dataset:subject" (or the subject alone when there is no dataset).
  std::string SubjectKey() const;
};

// Parses CSV text; errors name `source` and the line.
absl::StatusOr<std::vector<ManifestRow>> ParseManifest(absl::string_view text, absl::string_view source);
absl::StatusOr<std::vector<ManifestRow>> ReadManifest(const std::string& path);

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_MANIFEST_H_
