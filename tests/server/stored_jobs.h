// File: stored_jobs.h
//
// Job records and inputs for the job store tests (SQLite and PostgreSQL):
// small, deterministic, final states with an end time.
#ifndef MOTIONPRIOR_TESTS_SERVER_STORED_JOBS_H_
#define MOTIONPRIOR_TESTS_SERVER_STORED_JOBS_H_

#include <string>
#include <vector>

#include "motionprior/v1/motion_prior.pb.h"

namespace motionprior::testing {

inline v1::Job MakeRecord(const std::string& id, v1::JobState state, const std::string& request_id = "") {
  v1::Job job;
  job.set_job_id(id);
  job.set_state(state);
  job.set_request_id(request_id);
  job.set_create_time_s(1000);
  job.set_num_frames(3);
  if (state == v1::JOB_STATE_SUCCEEDED || state == v1::JOB_STATE_FAILED || state == v1::JOB_STATE_CANCELLED) {
    job.set_end_time_s(2000);
  }
  return job;
}

// `frames` clouds of `points` points (3 * points floats each).
inline v1::CompleteRequest MakeInput(int frames, int points) {
  v1::CompleteRequest input;
  for (int f = 0; f < frames; ++f) {
    v1::PointCloudFrame* frame = input.add_frames();
    frame->set_timestamp_s(0.1 * f);
    frame->mutable_points_m()->add_shape(points);
    frame->mutable_points_m()->add_shape(3);
    for (int i = 0; i < 3 * points; ++i) frame->mutable_points_m()->add_values(0.001f * i + f);
  }
  input.mutable_options()->set_max_iterations(7);
  return input;
}

inline std::vector<std::string> Ids(const std::vector<v1::Job>& jobs) {
  std::vector<std::string> ids;
  for (const v1::Job& j : jobs) ids.push_back(j.job_id());
  return ids;
}

}  // namespace motionprior::testing

#endif  // MOTIONPRIOR_TESTS_SERVER_STORED_JOBS_H_
