#include "core/io/npy_tensor.h"

#include "absl/strings/string_view.h"
#include <ATen/ATen.h>

#include <cstring>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/util/status_macros.h"

namespace motionprior::io {
namespace {

std::string ShapeText(const std::vector<int64_t>& shape) {
  std::vector<std::string> parts;
  for (int64_t d : shape) parts.push_back(d < 0 ? "N" : absl::StrCat(d));
  return absl::StrCat("(", absl::StrJoin(parts, ", "), shape.size() == 1 ? ",)" : ")");
}

template <typename From, typename To>
at::Tensor WidenCopy(const NpyArray& array, at::ScalarType dtype) {
  at::Tensor out = at::empty(array.shape, at::TensorOptions().dtype(dtype));
  const From* src = reinterpret_cast<const From*>(array.data.data());
  To* dst = out.data_ptr<To>();
  const int64_t n = array.NumElements();
  for (int64_t i = 0; i < n; ++i) dst[i] = static_cast<To>(src[i]);
  return out;
}

at::Tensor RawCopy(const NpyArray& array, at::ScalarType dtype) {
  at::Tensor out = at::empty(array.shape, at::TensorOptions().dtype(dtype));
  if (!array.data.empty()) std::memcpy(out.data_ptr(), array.data.data(), array.data.size());
  return out;
}

}  // namespace

absl::StatusOr<at::Tensor> NpyToTensor(const NpyArray& array, absl::string_view what) {
  switch (array.dtype) {
    case NpyDType::kBool: return RawCopy(array, at::kBool);
    case NpyDType::kInt8: return RawCopy(array, at::kChar);
    case NpyDType::kInt16: return RawCopy(array, at::kShort);
    case NpyDType::kInt32: return RawCopy(array, at::kInt);
    case NpyDType::kInt64: return RawCopy(array, at::kLong);
    case NpyDType::kUInt8: return RawCopy(array, at::kByte);
    case NpyDType::kUInt16: return WidenCopy<uint16_t, int64_t>(array, at::kLong);
    case NpyDType::kUInt32: return WidenCopy<uint32_t, int64_t>(array, at::kLong);
    case NpyDType::kUInt64: return WidenCopy<uint64_t, int64_t>(array, at::kLong);
    case NpyDType::kFloat32: return RawCopy(array, at::kFloat);
    case NpyDType::kFloat64: return RawCopy(array, at::kDouble);
    case NpyDType::kBytes:
    case NpyDType::kUnicode: break;
  }
  return absl::InvalidArgumentError(absl::StrCat(what, ": expected a numeric array, got ", NpyDTypeName(array.dtype)));
}

absl::StatusOr<at::Tensor> NpyToFloat64(const NpyArray& array, absl::string_view what,
                                        const std::vector<int64_t>& expected_shape) {
  if (array.dtype != NpyDType::kFloat32 && array.dtype != NpyDType::kFloat64) {
    return absl::InvalidArgumentError(
        absl::StrCat(what, ": expected float32 or float64, got ", NpyDTypeName(array.dtype)));
  }
  if (!expected_shape.empty()) {
    bool match = expected_shape.size() == array.shape.size();
    for (size_t d = 0; match && d < expected_shape.size(); ++d) {
      match = expected_shape[d] < 0 || expected_shape[d] == array.shape[d];
    }
    if (!match) {
      return absl::InvalidArgumentError(absl::StrCat(what, ": expected shape ", ShapeText(expected_shape), ", got ",
                                                     array.ShapeString()));
    }
  }
  MP_ASSIGN_OR_RETURN(at::Tensor tensor, NpyToTensor(array, what));
  tensor = tensor.to(at::kDouble);
  if (tensor.numel() > 0 && !at::isfinite(tensor).all().item<bool>()) {
    const int64_t bad = (~at::isfinite(tensor)).sum().item<int64_t>();
    return absl::InvalidArgumentError(absl::StrCat(what, ": contains ", bad, " NaN or infinite values"));
  }
  return tensor;
}

NpyArray TensorToNpy(const at::Tensor& tensor) {
  at::Tensor t = tensor.detach().to(at::kCPU).contiguous();
  NpyArray array;
  array.shape.assign(t.sizes().begin(), t.sizes().end());
  switch (t.scalar_type()) {
    case at::kBool: array.dtype = NpyDType::kBool; break;
    case at::kChar: array.dtype = NpyDType::kInt8; break;
    case at::kShort: array.dtype = NpyDType::kInt16; break;
    case at::kInt: array.dtype = NpyDType::kInt32; break;
    case at::kLong: array.dtype = NpyDType::kInt64; break;
    case at::kByte: array.dtype = NpyDType::kUInt8; break;
    case at::kDouble: array.dtype = NpyDType::kFloat64; break;
    default:
      t = t.to(at::kFloat);
      array.dtype = NpyDType::kFloat32;
      break;
  }
  array.item_size = static_cast<int64_t>(t.element_size());
  array.data.resize(t.numel() * array.item_size);
  if (!array.data.empty()) std::memcpy(array.data.data(), t.data_ptr(), array.data.size());
  return array;
}

}  // namespace motionprior::io
