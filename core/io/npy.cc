#include "core/io/npy.h"

#include "absl/strings/string_view.h"
#include <algorithm>
#include <cstring>
#include <limits>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "core/util/status_macros.h"

namespace motionprior::io {
namespace {

constexpr absl::string_view kMagic = "\x93NUMPY";
// Refuse absurd headers/arrays before allocating: 2^40 bytes is far beyond any
// body model or motion file.
constexpr int64_t kMaxArrayBytes = int64_t{1} << 40;

struct DTypeInfo {
  NpyDType dtype;
  int64_t item_size;
  bool big_endian;
};

absl::StatusOr<DTypeInfo> ParseDescr(absl::string_view descr, absl::string_view what) {
  if (descr.size() < 2) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": unsupported dtype '", descr, "'"));
  }
  const char order = descr[0];
  const char kind = descr[1];
  if (order != '<' && order != '>' && order != '|' && order != '=') {
    return absl::InvalidArgumentError(absl::StrCat(what, ": unsupported dtype '", descr, "'"));
  }
  int64_t width = 0;
  if (!absl::SimpleAtoi(descr.substr(2), &width) || width <= 0) {
    if (kind == 'O') {
      return absl::InvalidArgumentError(absl::StrCat(
          what, ": pickled object arrays ('", descr, "') are not supported; save the array with a numeric dtype"));
    }
    return absl::InvalidArgumentError(absl::StrCat(what, ": unsupported dtype '", descr, "'"));
  }
  DTypeInfo info{NpyDType::kFloat64, width, order == '>'};
  switch (kind) {
    case 'f':
      if (width == 4) info.dtype = NpyDType::kFloat32;
      else if (width == 8) info.dtype = NpyDType::kFloat64;
      else return absl::InvalidArgumentError(absl::StrCat(what, ": unsupported float width in dtype '", descr, "'"));
      return info;
    case 'i':
    case 'u': {
      const bool is_signed = kind == 'i';
      switch (width) {
        case 1: info.dtype = is_signed ? NpyDType::kInt8 : NpyDType::kUInt8; return info;
        case 2: info.dtype = is_signed ? NpyDType::kInt16 : NpyDType::kUInt16; return info;
        case 4: info.dtype = is_signed ? NpyDType::kInt32 : NpyDType::kUInt32; return info;
        case 8: info.dtype = is_signed ? NpyDType::kInt64 : NpyDType::kUInt64; return info;
        default: break;
      }
      return absl::InvalidArgumentError(absl::StrCat(what, ": unsupported integer width in dtype '", descr, "'"));
    }
    case 'b':
      if (width != 1) break;
      info.dtype = NpyDType::kBool;
      return info;
    case 'S':
      info.dtype = NpyDType::kBytes;
      return info;
    case 'U':
      info.dtype = NpyDType::kUnicode;
      info.item_size = width * 4;
      return info;
    default:
      break;
  }
  return absl::InvalidArgumentError(absl::StrCat(what, ": unsupported dtype '", descr, "'"));
}

// Finds the value text of 'key' in the header dict, e.g. for "'shape': (3, 4), "
// returns "(3, 4)". The header is a Python literal written by NumPy; we accept
// exactly the three keys it writes.
absl::StatusOr<absl::string_view> DictValue(absl::string_view header, absl::string_view key, absl::string_view what) {
  const std::string quoted = absl::StrCat("'", key, "'");
  size_t pos = header.find(quoted);
  if (pos == absl::string_view::npos) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": .npy header has no '", key, "' entry"));
  }
  pos = header.find(':', pos + quoted.size());
  if (pos == absl::string_view::npos) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": malformed .npy header"));
  }
  absl::string_view rest = absl::StripLeadingAsciiWhitespace(header.substr(pos + 1));
  size_t end;
  if (!rest.empty() && rest[0] == '(') {
    end = rest.find(')');
    if (end == absl::string_view::npos) {
      return absl::InvalidArgumentError(absl::StrCat(what, ": malformed shape in .npy header"));
    }
    return rest.substr(0, end + 1);
  }
  if (!rest.empty() && (rest[0] == '\'' || rest[0] == '"')) {
    end = rest.find(rest[0], 1);
    if (end == absl::string_view::npos) {
      return absl::InvalidArgumentError(absl::StrCat(what, ": malformed .npy header"));
    }
    return rest.substr(1, end - 1);
  }
  end = rest.find_first_of(",}");
  return absl::StripTrailingAsciiWhitespace(rest.substr(0, end));
}

absl::StatusOr<std::vector<int64_t>> ParseShape(absl::string_view text, absl::string_view what) {
  absl::string_view inner = text;
  if (!absl::ConsumePrefix(&inner, "(") || !absl::ConsumeSuffix(&inner, ")")) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": malformed shape '", text, "'"));
  }
  std::vector<int64_t> shape;
  for (absl::string_view part : absl::StrSplit(inner, ',', absl::SkipWhitespace())) {
    int64_t dim = 0;
    if (!absl::SimpleAtoi(absl::StripAsciiWhitespace(absl::StripSuffix(absl::StripAsciiWhitespace(part), "L")), &dim) ||
        dim < 0) {
      return absl::InvalidArgumentError(absl::StrCat(what, ": malformed shape '", text, "'"));
    }
    shape.push_back(dim);
  }
  return shape;
}

// Reverses the bytes of every `item_size`-byte numeric item.
void SwapBytes(std::vector<uint8_t>* data, int64_t item_size) {
  for (size_t i = 0; i + item_size <= data->size(); i += item_size) {
    std::reverse(data->begin() + i, data->begin() + i + item_size);
  }
}

// Converts Fortran-ordered data (first index fastest) to C order.
std::vector<uint8_t> FortranToC(const std::vector<uint8_t>& data, const std::vector<int64_t>& shape,
                                int64_t item_size) {
  const size_t rank = shape.size();
  std::vector<uint8_t> out(data.size());
  int64_t count = 1;
  for (int64_t d : shape) count *= d;
  std::vector<int64_t> f_stride(rank, 1);
  for (size_t d = 1; d < rank; ++d) f_stride[d] = f_stride[d - 1] * shape[d - 1];
  std::vector<int64_t> index(rank, 0);
  for (int64_t c = 0; c < count; ++c) {
    int64_t f = 0;
    for (size_t d = 0; d < rank; ++d) f += index[d] * f_stride[d];
    std::memcpy(out.data() + c * item_size, data.data() + f * item_size, item_size);
    for (size_t d = rank; d-- > 0;) {  // Advance the C-order multi-index.
      if (++index[d] < shape[d]) break;
      index[d] = 0;
    }
  }
  return out;
}

std::string DescrFor(const NpyArray& array) {
  switch (array.dtype) {
    case NpyDType::kBool: return "|b1";
    case NpyDType::kInt8: return "|i1";
    case NpyDType::kInt16: return "<i2";
    case NpyDType::kInt32: return "<i4";
    case NpyDType::kInt64: return "<i8";
    case NpyDType::kUInt8: return "|u1";
    case NpyDType::kUInt16: return "<u2";
    case NpyDType::kUInt32: return "<u4";
    case NpyDType::kUInt64: return "<u8";
    case NpyDType::kFloat32: return "<f4";
    case NpyDType::kFloat64: return "<f8";
    case NpyDType::kBytes: return absl::StrCat("|S", array.item_size);
    case NpyDType::kUnicode: return absl::StrCat("<U", array.item_size / 4);
  }
  return "<f8";
}

template <typename T>
NpyArray FromValues(NpyDType dtype, std::vector<int64_t> shape, const T* values) {
  NpyArray array;
  array.dtype = dtype;
  array.item_size = sizeof(T);
  array.shape = std::move(shape);
  const int64_t count = array.NumElements();
  array.data.resize(count * sizeof(T));
  if (count > 0) std::memcpy(array.data.data(), values, count * sizeof(T));
  return array;
}

}  // namespace

std::string NpyDTypeName(NpyDType dtype) {
  switch (dtype) {
    case NpyDType::kBool: return "bool";
    case NpyDType::kInt8: return "int8";
    case NpyDType::kInt16: return "int16";
    case NpyDType::kInt32: return "int32";
    case NpyDType::kInt64: return "int64";
    case NpyDType::kUInt8: return "uint8";
    case NpyDType::kUInt16: return "uint16";
    case NpyDType::kUInt32: return "uint32";
    case NpyDType::kUInt64: return "uint64";
    case NpyDType::kFloat32: return "float32";
    case NpyDType::kFloat64: return "float64";
    case NpyDType::kBytes: return "bytes";
    case NpyDType::kUnicode: return "str";
  }
  return "unknown";
}

int64_t NpyArray::NumElements() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

std::string NpyArray::ShapeString() const {
  if (shape.size() == 1) return absl::StrCat("(", shape[0], ",)");
  return absl::StrCat("(", absl::StrJoin(shape, ", "), ")");
}

std::string NpyArray::StringAt(int64_t index) const {
  if (index < 0 || index >= NumElements()) return "";
  const uint8_t* item = data.data() + index * item_size;
  std::string out;
  if (dtype == NpyDType::kBytes) {
    out.assign(reinterpret_cast<const char*>(item), item_size);
  } else if (dtype == NpyDType::kUnicode) {
    for (int64_t i = 0; i < item_size / 4; ++i) {
      uint32_t cp;
      std::memcpy(&cp, item + 4 * i, 4);
      if (cp < 0x80) {
        out.push_back(static_cast<char>(cp));
      } else if (cp < 0x800) {
        out.push_back(static_cast<char>(0xC0 | (cp >> 6)));
        out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
      } else if (cp < 0x10000) {
        out.push_back(static_cast<char>(0xE0 | (cp >> 12)));
        out.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
        out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
      } else {
        out.push_back(static_cast<char>(0xF0 | (cp >> 18)));
        out.push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
        out.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
        out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
      }
    }
  } else {
    return "";
  }
  while (!out.empty() && out.back() == '\0') out.pop_back();
  return out;
}

NpyArray NpyArray::FromFloat32(std::vector<int64_t> shape, const float* values) {
  return FromValues(NpyDType::kFloat32, std::move(shape), values);
}
NpyArray NpyArray::FromFloat64(std::vector<int64_t> shape, const double* values) {
  return FromValues(NpyDType::kFloat64, std::move(shape), values);
}
NpyArray NpyArray::FromInt64(std::vector<int64_t> shape, const int64_t* values) {
  return FromValues(NpyDType::kInt64, std::move(shape), values);
}
NpyArray NpyArray::FromUInt32(std::vector<int64_t> shape, const uint32_t* values) {
  return FromValues(NpyDType::kUInt32, std::move(shape), values);
}
NpyArray NpyArray::FromString(const std::string& value) {
  NpyArray array;
  array.dtype = NpyDType::kUnicode;
  // Store as UTF-32 code units; ASCII/Latin-1 is what model files use.
  std::vector<uint32_t> units;
  for (unsigned char c : value) units.push_back(c);
  if (units.empty()) units.push_back(0);
  array.item_size = static_cast<int64_t>(units.size()) * 4;
  array.data.resize(array.item_size);
  std::memcpy(array.data.data(), units.data(), array.item_size);
  return array;
}

absl::StatusOr<NpyArray> ParseNpy(absl::string_view bytes, absl::string_view what) {
  if (bytes.size() < 10 || bytes.substr(0, kMagic.size()) != kMagic) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": not a .npy array (bad magic bytes)"));
  }
  const uint8_t major = static_cast<uint8_t>(bytes[6]);
  size_t header_len = 0;
  size_t header_start = 0;
  if (major == 1) {
    header_len = static_cast<uint8_t>(bytes[8]) | (static_cast<uint8_t>(bytes[9]) << 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) return absl::InvalidArgumentError(absl::StrCat(what, ": truncated .npy header"));
    header_len = 0;
    for (int i = 0; i < 4; ++i) header_len |= static_cast<size_t>(static_cast<uint8_t>(bytes[8 + i])) << (8 * i);
    header_start = 12;
  } else {
    return absl::InvalidArgumentError(absl::StrCat(what, ": unsupported .npy version ", int{major}));
  }
  if (header_start + header_len > bytes.size()) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": truncated .npy header"));
  }
  const absl::string_view header = bytes.substr(header_start, header_len);

  MP_ASSIGN_OR_RETURN(absl::string_view descr, DictValue(header, "descr", what));
  MP_ASSIGN_OR_RETURN(absl::string_view fortran_text, DictValue(header, "fortran_order", what));
  MP_ASSIGN_OR_RETURN(absl::string_view shape_text, DictValue(header, "shape", what));
  MP_ASSIGN_OR_RETURN(DTypeInfo info, ParseDescr(descr, what));
  MP_ASSIGN_OR_RETURN(std::vector<int64_t> shape, ParseShape(shape_text, what));
  bool fortran_order;
  if (fortran_text == "True") fortran_order = true;
  else if (fortran_text == "False") fortran_order = false;
  else return absl::InvalidArgumentError(absl::StrCat(what, ": malformed fortran_order '", fortran_text, "'"));

  NpyArray array;
  array.dtype = info.dtype;
  array.item_size = info.item_size;
  array.shape = std::move(shape);
  int64_t count = 1;
  for (int64_t d : array.shape) {
    if (d != 0 && count > kMaxArrayBytes / d) {
      return absl::InvalidArgumentError(absl::StrCat(what, ": array shape ", array.ShapeString(), " is too large"));
    }
    count *= d;
  }
  if (count > kMaxArrayBytes / std::max<int64_t>(1, array.item_size)) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": array shape ", array.ShapeString(), " is too large"));
  }
  const size_t payload = static_cast<size_t>(count * array.item_size);
  const size_t data_start = header_start + header_len;
  if (bytes.size() - data_start < payload) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": truncated data: shape ", array.ShapeString(), " of ",
                                                   NpyDTypeName(array.dtype), " needs ", payload, " bytes, file has ",
                                                   bytes.size() - data_start));
  }
  array.data.assign(bytes.begin() + data_start, bytes.begin() + data_start + payload);
  if (info.big_endian && array.dtype != NpyDType::kBytes) {
    SwapBytes(&array.data, array.dtype == NpyDType::kUnicode ? 4 : array.item_size);
  }
  if (fortran_order && array.shape.size() > 1) {
    array.data = FortranToC(array.data, array.shape, array.item_size);
  }
  return array;
}

std::string SerializeNpy(const NpyArray& array) {
  std::string shape = array.shape.size() == 1 ? absl::StrCat("(", array.shape[0], ",)")
                                              : absl::StrCat("(", absl::StrJoin(array.shape, ", "), ")");
  std::string header =
      absl::StrCat("{'descr': '", DescrFor(array), "', 'fortran_order': False, 'shape': ", shape, ", }");
  // Pad with spaces so that magic + 4 + header + '\n' is a multiple of 64,
  // as NumPy does (keeps the data aligned for memory mapping).
  const size_t unpadded = kMagic.size() + 4 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header.push_back('\n');
  std::string out(kMagic);
  out.push_back('\x01');
  out.push_back('\x00');
  out.push_back(static_cast<char>(header.size() & 0xFF));
  out.push_back(static_cast<char>((header.size() >> 8) & 0xFF));
  out += header;
  out.append(reinterpret_cast<const char*>(array.data.data()), array.data.size());
  return out;
}

}  // namespace motionprior::io
