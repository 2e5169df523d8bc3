#include "core/io/npy_values.h"

#include <cstring>
#include <limits>

#include "absl/strings/str_cat.h"

namespace motionprior::io {
namespace {

template <typename T>
T Load(const NpyArray& array, int64_t index) {
  T value;
  std::memcpy(&value, array.data.data() + index * sizeof(T), sizeof(T));
  return value;
}

}  // namespace

absl::StatusOr<std::vector<double>> NpyToDoubles(const NpyArray& array, const std::string& what) {
  const int64_t n = array.NumElements();
  std::vector<double> out(n);
  if (array.dtype == NpyDType::kFloat32) {
    for (int64_t i = 0; i < n; ++i) out[i] = Load<float>(array, i);
  } else if (array.dtype == NpyDType::kFloat64) {
    for (int64_t i = 0; i < n; ++i) out[i] = Load<double>(array, i);
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat(what, ": expected float32 or float64, got ", NpyDTypeName(array.dtype)));
  }
  return out;
}

absl::StatusOr<std::vector<int64_t>> NpyToInt64s(const NpyArray& array, const std::string& what) {
  const int64_t n = array.NumElements();
  std::vector<int64_t> out(n);
  for (int64_t i = 0; i < n; ++i) {
    switch (array.dtype) {
      case NpyDType::kInt8: out[i] = Load<int8_t>(array, i); break;
      case NpyDType::kInt16: out[i] = Load<int16_t>(array, i); break;
      case NpyDType::kInt32: out[i] = Load<int32_t>(array, i); break;
      case NpyDType::kInt64: out[i] = Load<int64_t>(array, i); break;
      case NpyDType::kUInt8: out[i] = Load<uint8_t>(array, i); break;
      case NpyDType::kUInt16: out[i] = Load<uint16_t>(array, i); break;
      case NpyDType::kUInt32: out[i] = Load<uint32_t>(array, i); break;
      case NpyDType::kUInt64: {
        const uint64_t v = Load<uint64_t>(array, i);
        if (v > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
          return absl::InvalidArgumentError(absl::StrCat(what, "[", i, "]: ", v, " is too large"));
        }
        out[i] = static_cast<int64_t>(v);
        break;
      }
      default:
        return absl::InvalidArgumentError(
            absl::StrCat(what, ": expected an integer dtype, got ", NpyDTypeName(array.dtype)));
    }
  }
  return out;
}

}  // namespace motionprior::io
