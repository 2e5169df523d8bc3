// File: npy_tensor.h
//
// Conversions between NpyArray (npy.h) and at::Tensor, with the checks that
// loaders need: expected rank/shape, floating dtype, finite values. Errors name
// the array (`what`, e.g. "model.npz:shapedirs") and what was expected.
#ifndef MOTIONPRIOR_CORE_IO_NPY_TENSOR_H_
#define MOTIONPRIOR_CORE_IO_NPY_TENSOR_H_

#include "absl/strings/string_view.h"
#include <ATen/core/Tensor.h>

#include <cstdint>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/io/npy.h"

namespace motionprior::io {

// A numeric array as a CPU tensor of the same dtype (unsigned 16/32/64-bit
// integers become int64; bool becomes bool). String arrays are an error.
absl::StatusOr<at::Tensor> NpyToTensor(const NpyArray& array, absl::string_view what);

// A floating-point array (float32 or float64) as a float64 tensor, checked to
// be finite. With a non-empty `expected_shape`, each entry >= 0 must match
// exactly and -1 matches any size.
absl::StatusOr<at::Tensor> NpyToFloat64(const NpyArray& array, absl::string_view what,
                                        const std::vector<int64_t>& expected_shape = {});

// A tensor (any numeric dtype, any device, contiguous or not) as an NpyArray.
NpyArray TensorToNpy(const at::Tensor& tensor);

}  // namespace motionprior::io

#endif  // MOTIONPRIOR_CORE_IO_NPY_TENSOR_H_
