// File: point_cloud_files.h
//
// Completion input files: sequences of unordered point clouds with
// timestamps, read without libtorch (library motionprior_io, torch-free), so
// that the CLI, the tools and the tests share one reader.
//
// ReadPointClouds(path) accepts:
//  (1) one .npz holding
//        points     float32/64 [F, P, 3]  (every frame P points), or
//        points     float32/64 [N, 3] + counts  integer [F]  (ragged: frame f
//                   holds the next counts[f] rows),
//        timestamps float32/64 [F] seconds (optional with input_fps: k / fps);
//  (2) a folder of .ply (ASCII, binary_little_endian or binary_big_endian;
//      the vertex element's x, y, z; other properties and elements ignored)
//      and/or .xyz files (one point per line: x y z, separated by spaces,
//      tabs or commas; further columns ignored; '#' comments), one frame per
//      file in file-name order (zero-pad frame numbers), with timestamps from
//      the folder's timestamps.txt (one "name seconds" line per file, name
//      with or without its extension; '#' comments) or else from input_fps.
// Coordinates are metres, Y up. Every frame needs at least one point, every
// number must be finite and timestamps strictly increasing; errors name the
// file, the line (text formats) or the array, and what is wrong.
#ifndef MOTIONPRIOR_CORE_IO_POINT_CLOUD_FILES_H_
#define MOTIONPRIOR_CORE_IO_POINT_CLOUD_FILES_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/io/point_cloud_frame.h"

namespace motionprior::io {

struct PointCloudReadOptions {
  // > 0: frame k is at k / input_fps seconds when the input carries no
  // timestamps (a folder without timestamps.txt, an .npz without
  // "timestamps"). Timestamps in the input win.
  double input_fps = 0.0;
};

// An .npz file or a folder of .ply / .xyz files (above).
absl::StatusOr<std::vector<PointCloudFrame>> ReadPointClouds(const std::string& path,
                                                                     const PointCloudReadOptions& options = {});

// One frame's points [P, 3] (flat x, y, z) from a .ply or an .xyz file.
absl::StatusOr<std::vector<float>> ReadPlyPoints(const std::string& path);
absl::StatusOr<std::vector<float>> ReadXyzPoints(const std::string& path);

// Writes `frames` as the .npz of (1): dense when every frame has the same
// point count, ragged (points + counts) otherwise.
absl::Status WritePointCloudsNpz(const std::string& path, const std::vector<PointCloudFrame>& frames);

}  // namespace motionprior::io

#endif  // MOTIONPRIOR_CORE_IO_POINT_CLOUD_FILES_H_
