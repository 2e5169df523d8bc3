#include "tests/server/job_test_support.h"

#include <ATen/ATen.h>

#include "core/geometry/surface_sampling.h"
#include "core/util/status_macros.h"

namespace motionprior::testing {

absl::StatusOr<std::vector<client::PointCloudFrame>> MakeTestClouds(const model::MotionPriorRuntime& runtime,
                                                                    const TestCloudOptions& options) {
  const double duration = (options.frames - 1) / options.fps;
  MP_ASSIGN_OR_RETURN(std::vector<model::Latents> samples,
                      runtime.Sample({.count = 1, .duration = duration, .seed = options.seed}));
  at::Tensor times = at::arange(options.frames, at::kDouble) / options.fps;
  MP_ASSIGN_OR_RETURN(model::DecodedMotion decoded, runtime.Decode(samples[0], times, {.vertices = true}));
  MP_ASSIGN_OR_RETURN(at::Tensor points,
                      geometry::SampleSurface(decoded.vertices, runtime.body_model().data().faces,
                                              {.points_per_frame = options.points_per_frame,
                                               .noise_std = options.noise_std_m,
                                               .seed = options.seed}));
  points = points.to(at::kFloat).contiguous();
  std::vector<client::PointCloudFrame> frames(options.frames);
  for (int f = 0; f < options.frames; ++f) {
    frames[f].timestamp_s = options.start_time_s + f / options.fps;
    const float* begin = points[f].data_ptr<float>();
    frames[f].points_m.assign(begin, begin + options.points_per_frame * 3);
  }
  return frames;
}

}  // namespace motionprior::testing
