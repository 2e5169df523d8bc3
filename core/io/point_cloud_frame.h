// File: point_cloud_frame.h
//
// PointCloudFrame: one captured frame of the completion input, an unordered
// point cloud at a timestamp. Plain data (no libtorch, no protobuf), shared by
// the file readers (core/io/point_cloud_files.h), the client library (upload,
// as client::PointCloudFrame) and the tools.
#ifndef MOTIONPRIOR_CORE_IO_POINT_CLOUD_FRAME_H_
#define MOTIONPRIOR_CORE_IO_POINT_CLOUD_FRAME_H_

#include <cstdint>
#include <vector>

namespace motionprior::io {

struct PointCloudFrame {
  // Seconds on any clock; a sequence's timestamps are strictly increasing.
  double timestamp_s = 0.0;
  // [P, 3] row-major x, y, z in metres, Y up.
  std::vector<float> points_m;

  int64_t num_points() const { return static_cast<int64_t>(points_m.size() / 3); }
};

}  // namespace motionprior::io

#endif  // MOTIONPRIOR_CORE_IO_POINT_CLOUD_FRAME_H_
