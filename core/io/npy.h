// File: npy.h
//
// A small reader and writer for NumPy's .npy format (versions 1.0, 2.0, 3.0),
// the building block of .npz archives (npz.h), which is how SMPL-family body
// models and AMASS motions are distributed.
//
// Supported: little- and big-endian numeric dtypes (f4 f8 i1 i2 i4 i8 u1 u2 u4
// u8 b1), fixed-width strings (S, U), C and Fortran order. Pickled object
// arrays ('|O') are rejected with a clear error: reading them would mean
// running a pickle interpreter on untrusted input.
//
// An NpyArray always holds its data in C order and native (little-endian)
// byte order; Fortran-ordered and big-endian inputs are converted on parse.
#ifndef MOTIONPRIOR_CORE_IO_NPY_H_
#define MOTIONPRIOR_CORE_IO_NPY_H_

#include "absl/strings/string_view.h"
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace motionprior::io {

enum class NpyDType {
  kBool,
  kInt8,
  kInt16,
  kInt32,
  kInt64,
  kUInt8,
  kUInt16,
  kUInt32,
  kUInt64,
  kFloat32,
  kFloat64,
  kBytes,    // 'S<n>': n bytes per item.
  kUnicode,  // 'U<n>': n UTF-32 code points per item.
};

// The dtype's name as NumPy writes it, e.g. "float32".
std::string NpyDTypeName(NpyDType dtype);

struct NpyArray {
  NpyDType dtype = NpyDType::kFloat64;
  // Bytes per item (for kBytes and kUnicode this depends on the string width).
  int64_t item_size = 8;
  std::vector<int64_t> shape;  // Empty for a 0-d (scalar) array.
  std::vector<uint8_t> data;   // C order, little-endian, NumElements()*item_size bytes.

  int64_t NumElements() const;
  // "(6890, 3)"-style shape string for messages.
  std::string ShapeString() const;
  // For a kBytes or kUnicode array: item `index` as UTF-8 (trailing NULs cut).
  // For any other dtype returns an empty string.
  std::string StringAt(int64_t index) const;

  // Typed constructors for writers and tests.
  static NpyArray FromFloat32(std::vector<int64_t> shape, const float* values);
  static NpyArray FromFloat64(std::vector<int64_t> shape, const double* values);
  static NpyArray FromInt64(std::vector<int64_t> shape, const int64_t* values);
  static NpyArray FromUInt32(std::vector<int64_t> shape, const uint32_t* values);
  static NpyArray FromString(const std::string& value);  // 0-d '<U' array.
};

// Parses the bytes of one .npy file. `what` names the source in error messages
// (e.g. "model.npz:shapedirs").
absl::StatusOr<NpyArray> ParseNpy(absl::string_view bytes, absl::string_view what);

// Serializes `array` as a version 1.0 .npy file (C order, little-endian).
std::string SerializeNpy(const NpyArray& array);

}  // namespace motionprior::io

#endif  // MOTIONPRIOR_CORE_IO_NPY_H_
