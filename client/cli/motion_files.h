// File: motion_files.h
//
// The file formats of the `motionprior` CLI, read and written without
// libtorch (npz through core/io/npy + npz, which are torch-free).
//
// Motion (encode input), by extension:
//   .npz   BodyMotion layout (motionprior-import --npz writes it):
//          rotations [T, 20, 6] (or [T, 20, 3] axis-angle, [T, 20, 3, 3]
//          matrices: the format follows the shape), translation [T, 3] m,
//          timestamps [T] s (or fps [1]: t = k / fps), betas [S] (optional).
//   .json  {"rotation_format": "6d" | "axis_angle" | "matrix", "rotations": [...],
//           "translation": [...], "timestamps": [...], "betas": [...], "fps": 30}
//          (arrays nested or flat, row-major).
//   .csv   a header line, then one line per frame: time_s, tx, ty, tz and the
//          20 joints' rotations (6, 3 or 9 numbers each: the format follows
//          the column count). Lines starting with '#' are skipped.
// Latents (encode output, decode / sample input): .npz or .json with z, mu,
// sigma ([m, D]), betas, origin_m, duration_s, start_time_s, heading_rad,
// model_version.
// Decoded motion (decode / sample output): .csv (time_s, tx, ty, tz,
// rotations, then joint positions when present), .npz (timestamps,
// rotations, translation, joints, vertices, betas), .json, or .bvh (text the
// server made).
#ifndef MOTIONPRIOR_CLIENT_CLI_MOTION_FILES_H_
#define MOTIONPRIOR_CLIENT_CLI_MOTION_FILES_H_

#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "client/motionprior_client.h"

namespace motionprior::cli {

absl::StatusOr<client::PoseSequence> ReadMotionFile(const std::string& path);

absl::Status WriteLatentsFile(const std::string& path, const client::Latents& latents);
absl::StatusOr<client::Latents> ReadLatentsFile(const std::string& path);

absl::Status WriteDecodedFile(const std::string& path, const client::DecodedMotion& decoded);

// Timestamps from "0,0.1,0.25" or a file of numbers (one per line or comma separated).
absl::StatusOr<std::vector<double>> ParseTimestamps(const std::string& text, const std::string& source);

nlohmann::json LatentsToJson(const client::Latents& latents);
nlohmann::json DecodedToJson(const client::DecodedMotion& decoded);
nlohmann::json ModelInfoToJson(const client::ModelInfo& info);

}  // namespace motionprior::cli

#endif  // MOTIONPRIOR_CLIENT_CLI_MOTION_FILES_H_
