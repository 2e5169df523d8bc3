// File: job_test_support.h
//
// Fixtures for the completion-job tests: point-cloud sequences sampled from
// the surface of the tiny prior's body posed by a motion the prior decodes
// (so completion has something real to fit), as the client sends them.
#ifndef MOTIONPRIOR_TESTS_SERVER_JOB_TEST_SUPPORT_H_
#define MOTIONPRIOR_TESTS_SERVER_JOB_TEST_SUPPORT_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "client/point_clouds.h"
#include "core/model/prior_runtime.h"

namespace motionprior::testing {

struct TestCloudOptions {
  int frames = 8;
  double fps = 10.0;
  double start_time_s = 0.0;
  int points_per_frame = 100;
  double noise_std_m = 0.005;
  uint64_t seed = 1;
};

// A motion drawn from the prior (seeded), decoded at the frame times, its
// posed mesh sampled uniformly by area.
absl::StatusOr<std::vector<client::PointCloudFrame>> MakeTestClouds(const model::MotionPriorRuntime& runtime,
                                                                    const TestCloudOptions& options = {});

}  // namespace motionprior::testing

#endif  // MOTIONPRIOR_TESTS_SERVER_JOB_TEST_SUPPORT_H_
