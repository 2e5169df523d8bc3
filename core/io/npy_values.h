// File: npy_values.h
//
// Numbers out of a parsed .npy array whatever its numeric dtype, for the
// torch-free file readers (point clouds here, the CLI's motion files). `what`
// names the source in errors, e.g. "walk.npz:timestamps".
#ifndef MOTIONPRIOR_CORE_IO_NPY_VALUES_H_
#define MOTIONPRIOR_CORE_IO_NPY_VALUES_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/io/npy.h"

namespace motionprior::io {

// float32 or float64 -> double (other dtypes: INVALID_ARGUMENT).
absl::StatusOr<std::vector<double>> NpyToDoubles(const NpyArray& array, const std::string& what);
// Any integer dtype -> int64 (unsigned 64-bit values above INT64_MAX and
// non-integer dtypes: INVALID_ARGUMENT).
absl::StatusOr<std::vector<int64_t>> NpyToInt64s(const NpyArray& array, const std::string& what);

}  // namespace motionprior::io

#endif  // MOTIONPRIOR_CORE_IO_NPY_VALUES_H_
