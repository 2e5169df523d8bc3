// File: npz.h
//
// Reads and writes NumPy .npz archives (a zip of .npy files, stored or
// deflated) through libzip. Keys are the member names without ".npy".
//
//   MP_ASSIGN_OR_RETURN(NpzArchive archive, ReadNpz("model.npz"));
//   const NpyArray* v = archive.Find("v_template");
#ifndef MOTIONPRIOR_CORE_IO_NPZ_H_
#define MOTIONPRIOR_CORE_IO_NPZ_H_

#include "absl/strings/string_view.h"
#include <map>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/io/npy.h"

namespace motionprior::io {

struct NpzArchive {
  std::string source;  // File name, for error messages.
  std::map<std::string, NpyArray> arrays;

  // Returns the array stored under `key`, or nullptr.
  const NpyArray* Find(absl::string_view key) const;
  // Like Find, but a missing key is an InvalidArgument error naming the file
  // and key.
  absl::StatusOr<const NpyArray*> Get(absl::string_view key) const;
};

// Reads every member of the .npz file at `path`.
absl::StatusOr<NpzArchive> ReadNpz(const std::string& path);
// Reads an .npz archive held in memory; `source` names it in messages.
absl::StatusOr<NpzArchive> ParseNpz(absl::string_view bytes, absl::string_view source);

// Writes `arrays` to `path` (deflate-compressed when `compress`). The file is
// written to a temporary name first and renamed, so a failure never leaves a
// half-written archive under `path`.
absl::Status WriteNpz(const std::string& path, const std::map<std::string, NpyArray>& arrays, bool compress = true);

}  // namespace motionprior::io

#endif  // MOTIONPRIOR_CORE_IO_NPZ_H_
