// File: gzip_file.h
//
// Whole-file reads that transparently gunzip: the shared data stores capture
// files (`*.bvh.gz`, `*.amc.gz`) and large MakeHuman files (`*.obj.gz`,
// `*.target.gz`) compressed, and users have plain ones. zlib's gzread passes
// files without the gzip header through unchanged, so one call serves both.
#ifndef MOTIONPRIOR_CORE_IO_GZIP_FILE_H_
#define MOTIONPRIOR_CORE_IO_GZIP_FILE_H_

#include <string>

#include "absl/status/statusor.h"

namespace motionprior::io {

// The whole (decompressed) content of `path`. NotFound when it cannot be
// opened, DataLoss when the gzip stream is corrupt.
absl::StatusOr<std::string> ReadMaybeGzippedFile(const std::string& path);

}  // namespace motionprior::io

#endif  // MOTIONPRIOR_CORE_IO_GZIP_FILE_H_
