// File: plain_files.h
//
// Whole-file reads and writes and file-name extensions for the CLI's file
// formats (motion_files.h, point_cloud_files.h). Errors name the path.
#ifndef MOTIONPRIOR_CORE_IO_PLAIN_FILES_H_
#define MOTIONPRIOR_CORE_IO_PLAIN_FILES_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace motionprior::io {

// The lower-case extension without the dot ("npz", "json", "csv", "bvh").
std::string Extension(const std::string& path);

// The file's bytes (NOT_FOUND when missing or unreadable).
absl::StatusOr<std::string> ReadTextFile(const std::string& path);
// Writes `text` (any bytes) to `path`: PERMISSION_DENIED when it cannot be
// opened, DATA_LOSS when the write or the close fails.
absl::Status WriteTextFile(const std::string& path, const std::string& text);

}  // namespace motionprior::io

#endif  // MOTIONPRIOR_CORE_IO_PLAIN_FILES_H_
