// File: text_file.h
//
// Reads a text file that may be gzip-compressed (the shared MakeHuman data
// stores its large files as *.gz). zlib's gzread passes plain files through,
// so one call serves both.
#ifndef MOTIONPRIOR_CORE_BODY_MAKEHUMAN_TEXT_FILE_H_
#define MOTIONPRIOR_CORE_BODY_MAKEHUMAN_TEXT_FILE_H_

#include <string>

#include "absl/status/statusor.h"

namespace motionprior::body::makehuman {

// The whole (decompressed) content of `path`. NotFound when it is missing,
// DataLoss when the gzip stream is corrupt.
absl::StatusOr<std::string> ReadTextFile(const std::string& path);

}  // namespace motionprior::body::makehuman

#endif  // MOTIONPRIOR_CORE_BODY_MAKEHUMAN_TEXT_FILE_H_
