// File: status_macros.h
//
// Early-return helpers for absl::Status / absl::StatusOr, in the style used
// inside Google code bases:
//
//   MP_RETURN_IF_ERROR(Validate(options));
//   MP_ASSIGN_OR_RETURN(BodyModel model, BodyModel::Load(path));
#ifndef MOTIONPRIOR_CORE_UTIL_STATUS_MACROS_H_
#define MOTIONPRIOR_CORE_UTIL_STATUS_MACROS_H_

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define MP_STATUS_CONCAT_INNER_(a, b) a##b
#define MP_STATUS_CONCAT_(a, b) MP_STATUS_CONCAT_INNER_(a, b)

#define MP_RETURN_IF_ERROR(expr)                 \
  do {                                           \
    const ::absl::Status mp_status_ = (expr);    \
    if (!mp_status_.ok()) return mp_status_;     \
  } while (false)

#define MP_ASSIGN_OR_RETURN(lhs, expr) \
  MP_ASSIGN_OR_RETURN_IMPL_(MP_STATUS_CONCAT_(mp_statusor_, __LINE__), lhs, expr)

#define MP_ASSIGN_OR_RETURN_IMPL_(statusor, lhs, expr) \
  auto statusor = (expr);                              \
  if (!statusor.ok()) return statusor.status();        \
  lhs = std::move(statusor).value()

#endif  // MOTIONPRIOR_CORE_UTIL_STATUS_MACROS_H_
