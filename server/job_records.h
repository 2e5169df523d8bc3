// File: job_records.h
//
// How both job stores write and read a job's parts: the record without its
// latents (those are the result), and stored bytes that no longer parse as
// DATA_LOSS naming the job.
#ifndef MOTIONPRIOR_SERVER_JOB_RECORDS_H_
#define MOTIONPRIOR_SERVER_JOB_RECORDS_H_

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "motionprior/v1/motion_prior.pb.h"

namespace motionprior::server {

inline bool IsFinalJobState(v1::JobState state) {
  return state == v1::JOB_STATE_SUCCEEDED || state == v1::JOB_STATE_FAILED || state == v1::JOB_STATE_CANCELLED;
}

inline std::string SerializedMessage(const google::protobuf::Message& message) {
  std::string bytes;
  message.SerializeToString(&bytes);
  return bytes;
}

// The record as stored: everything but the latents (kept as the result).
inline std::string SerializedRecord(const v1::Job& record) {
  if (!record.has_latents()) return SerializedMessage(record);
  v1::Job copy = record;
  copy.clear_latents();
  return SerializedMessage(copy);
}

template <typename Message>
absl::StatusOr<Message> ParseStored(const std::string& bytes, const std::string& store, const std::string& job_id,
                                    const char* what) {
  Message message;
  if (!message.ParseFromString(bytes)) {
    return absl::DataLossError(absl::StrCat(store, ": job ", job_id, ": the stored ", what, " is unreadable"));
  }
  return message;
}

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_JOB_RECORDS_H_
