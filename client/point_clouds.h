// File: point_clouds.h
//
// PointCloudFrame: one captured frame of the completion input, an unordered
// point cloud at a timestamp. Plain data (no libtorch, no protobuf), shared by
// the client library (upload), the CLI's file readers
// (client/cli/point_cloud_files.h) and any tool that reads those files.
#ifndef MOTIONPRIOR_CLIENT_POINT_CLOUDS_H_
#define MOTIONPRIOR_CLIENT_POINT_CLOUDS_H_

#include <cstdint>
#include <vector>

namespace motionprior::client {

struct PointCloudFrame {
  // Seconds on any clock; a sequence's timestamps are strictly increasing.
  double timestamp_s = 0.0;
  // [P, 3] row-major x, y, z in metres, Y up.
  std::vector<float> points_m;

  int64_t num_points() const { return static_cast<int64_t>(points_m.size() / 3); }
};

}  // namespace motionprior::client

#endif  // MOTIONPRIOR_CLIENT_POINT_CLOUDS_H_
