// File: torch_boundary.h
//
// libtorch reports bad shapes, dtypes and internal failures by throwing
// c10::Error (and occasionally std::exception). motionprior's API edges return
// absl::Status instead, so every public entry point that runs tensor code wraps
// it with CatchTorchErrors, which turns an exception into an InternalError or
// InvalidArgumentError carrying `context` and the exception's first line.
//
//   return CatchTorchErrors("BodyModel::Forward", [&]() -> absl::StatusOr<Out> {
//     ... tensor code ...
//   });
#ifndef MOTIONPRIOR_CORE_UTIL_TORCH_BOUNDARY_H_
#define MOTIONPRIOR_CORE_UTIL_TORCH_BOUNDARY_H_

#include "absl/strings/string_view.h"
#include <exception>
#include <string>
#include <string_view>
#include <type_traits>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace motionprior {

// Converts the exception currently being handled into a Status. Call only from
// inside a catch block.
absl::Status StatusFromCurrentException(absl::string_view context);

// Runs `fn` (returning absl::Status or absl::StatusOr<T>) and converts any
// exception it throws into an error status.
template <typename Fn>
auto CatchTorchErrors(absl::string_view context, Fn&& fn) -> decltype(fn()) {
  try {
    return fn();
  } catch (...) {
    return StatusFromCurrentException(context);
  }
}

}  // namespace motionprior

#endif  // MOTIONPRIOR_CORE_UTIL_TORCH_BOUNDARY_H_
