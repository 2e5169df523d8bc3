// File: point_clouds.h
//
// client::PointCloudFrame: one captured frame of the completion input (an
// unordered point cloud at a timestamp). The struct lives with the torch-free
// file readers in core/io (point_cloud_frame.h, header only), so that the
// client uploads what those readers return without a copy.
#ifndef MOTIONPRIOR_CLIENT_POINT_CLOUDS_H_
#define MOTIONPRIOR_CLIENT_POINT_CLOUDS_H_

#include "core/io/point_cloud_frame.h"

namespace motionprior::client {

using PointCloudFrame = io::PointCloudFrame;

}  // namespace motionprior::client

#endif  // MOTIONPRIOR_CLIENT_POINT_CLOUDS_H_
