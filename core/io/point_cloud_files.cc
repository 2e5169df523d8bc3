#include "core/io/point_cloud_files.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "core/io/npy_values.h"
#include "core/io/plain_files.h"
#include "core/io/npz.h"
#include "core/util/status_macros.h"

namespace motionprior::io {
namespace {

namespace fs = std::filesystem;

constexpr char kTimestampsFile[] = "timestamps.txt";

// Text lines with 1-based numbers, '\r' of CRLF files cut.
std::vector<absl::string_view> Lines(absl::string_view text) {
  std::vector<absl::string_view> lines = absl::StrSplit(text, '\n');
  for (absl::string_view& line : lines) line = absl::StripSuffix(line, "\r");
  return lines;
}

// Fields separated by spaces, tabs or commas (empty fields dropped).
std::vector<absl::string_view> Fields(absl::string_view line) {
  return absl::StrSplit(line, absl::ByAnyChar(" \t,"), absl::SkipEmpty());
}

// One line of a plain-text list that holds data: its fields, the line as
// written (whitespace stripped) and "path:line" for errors.
struct DataLine {
  std::vector<absl::string_view> fields;
  absl::string_view text;
  int64_t number = 0;
  std::string where;
};

// Calls `visit` on every line of `text` that is neither blank nor a '#'
// comment, stopping at the first error it returns.
template <typename Visit>
absl::Status ForEachDataLine(absl::string_view text, const std::string& path, Visit visit) {
  int64_t line_number = 0;
  for (absl::string_view line : Lines(text)) {
    ++line_number;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line[0] == '#') continue;
    MP_RETURN_IF_ERROR(visit(DataLine{Fields(line), line, line_number, absl::StrCat(path, ":", line_number)}));
  }
  return absl::OkStatus();
}

absl::Status CheckPointFinite(const float* xyz, const std::string& where) {
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(xyz[k])) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": ", std::string(1, "xyz"[k]), " is not a finite number"));
    }
  }
  return absl::OkStatus();
}

// ---- PLY ----

enum class PlyFormat { kAscii, kBinaryLittle, kBinaryBig };

struct PlyProperty {
  std::string name;
  std::string type;        // scalar type, or the item type of a list
  std::string count_type;  // non-empty for lists
};

struct PlyElement {
  std::string name;
  int64_t count = 0;
  std::vector<PlyProperty> properties;
};

struct PlyHeader {
  PlyFormat format = PlyFormat::kAscii;
  std::vector<PlyElement> elements;
  size_t data_offset = 0;  // first byte after "end_header\n"
  int64_t data_line = 0;   // 1-based line number of the first data line (ASCII)
};

int PlyTypeSize(const std::string& type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "int" || type == "uint" || type == "int32" || type == "uint32" || type == "float" ||
      type == "float32") {
    return 4;
  }
  if (type == "double" || type == "float64") return 8;
  return 0;
}

absl::StatusOr<PlyHeader> ParsePlyHeader(const std::string& bytes, const std::string& path) {
  PlyHeader header;
  size_t pos = 0;
  int64_t line_number = 0;
  bool saw_format = false;
  while (true) {
    const size_t end = bytes.find('\n', pos);
    if (end == std::string::npos) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": the PLY header has no end_header line"));
    }
    ++line_number;
    absl::string_view line = absl::StripAsciiWhitespace(absl::string_view(bytes).substr(pos, end - pos));
    pos = end + 1;
    const std::string where = absl::StrCat(path, ":", line_number);
    if (line_number == 1) {
      if (line != "ply") return absl::InvalidArgumentError(absl::StrCat(where, ": not a PLY file (no \"ply\" line)"));
      continue;
    }
    std::vector<absl::string_view> f = absl::StrSplit(line, absl::ByAnyChar(" \t"), absl::SkipEmpty());
    if (f.empty() || f[0] == "comment" || f[0] == "obj_info") continue;
    if (f[0] == "end_header") break;
    if (f[0] == "format") {
      if (f.size() < 2) return absl::InvalidArgumentError(absl::StrCat(where, ": format line without a format"));
      if (f[1] == "ascii") {
        header.format = PlyFormat::kAscii;
      } else if (f[1] == "binary_little_endian") {
        header.format = PlyFormat::kBinaryLittle;
      } else if (f[1] == "binary_big_endian") {
        header.format = PlyFormat::kBinaryBig;
      } else {
        return absl::InvalidArgumentError(absl::StrCat(where, ": unknown PLY format \"", f[1], "\""));
      }
      saw_format = true;
    } else if (f[0] == "element") {
      PlyElement element;
      if (f.size() != 3 || !absl::SimpleAtoi(f[2], &element.count) || element.count < 0) {
        return absl::InvalidArgumentError(absl::StrCat(where, ": expected \"element NAME COUNT\""));
      }
      element.name = std::string(f[1]);
      header.elements.push_back(std::move(element));
    } else if (f[0] == "property") {
      if (header.elements.empty()) {
        return absl::InvalidArgumentError(absl::StrCat(where, ": property before any element"));
      }
      PlyProperty property;
      if (f.size() == 5 && f[1] == "list") {
        property.count_type = std::string(f[2]);
        property.type = std::string(f[3]);
        property.name = std::string(f[4]);
        if (PlyTypeSize(property.count_type) == 0) {
          return absl::InvalidArgumentError(absl::StrCat(where, ": unknown PLY type \"", property.count_type, "\""));
        }
      } else if (f.size() == 3) {
        property.type = std::string(f[1]);
        property.name = std::string(f[2]);
      } else {
        return absl::InvalidArgumentError(
            absl::StrCat(where, ": expected \"property TYPE NAME\" or \"property list COUNT_TYPE TYPE NAME\""));
      }
      if (PlyTypeSize(property.type) == 0) {
        return absl::InvalidArgumentError(absl::StrCat(where, ": unknown PLY type \"", property.type, "\""));
      }
      header.elements.back().properties.push_back(std::move(property));
    } else {
      return absl::InvalidArgumentError(absl::StrCat(where, ": unexpected header line \"", line, "\""));
    }
  }
  if (!saw_format) return absl::InvalidArgumentError(absl::StrCat(path, ": the PLY header has no format line"));
  header.data_offset = pos;
  header.data_line = line_number + 1;
  return header;
}

// Reads one binary scalar of `type` at `data` as double.
double ReadBinaryScalar(const char* data, const std::string& type, bool big_endian) {
  char buffer[8];
  const int size = PlyTypeSize(type);
  std::memcpy(buffer, data, size);
  if (big_endian) std::reverse(buffer, buffer + size);
  auto as = [&](auto zero) {
    decltype(zero) v;
    std::memcpy(&v, buffer, sizeof(v));
    return static_cast<double>(v);
  };
  if (type == "char" || type == "int8") return as(int8_t{});
  if (type == "uchar" || type == "uint8") return as(uint8_t{});
  if (type == "short" || type == "int16") return as(int16_t{});
  if (type == "ushort" || type == "uint16") return as(uint16_t{});
  if (type == "int" || type == "int32") return as(int32_t{});
  if (type == "uint" || type == "uint32") return as(uint32_t{});
  if (type == "float" || type == "float32") return as(float{});
  return as(double{});
}

// The indices of x, y, z among the vertex element's properties.
absl::StatusOr<std::array<int, 3>> VertexXyz(const PlyElement& vertex, const std::string& path) {
  std::array<int, 3> index = {-1, -1, -1};
  for (int p = 0; p < static_cast<int>(vertex.properties.size()); ++p) {
    for (int k = 0; k < 3; ++k) {
      if (vertex.properties[p].name == std::string(1, "xyz"[k]) && vertex.properties[p].count_type.empty()) {
        index[k] = p;
      }
    }
  }
  for (int k = 0; k < 3; ++k) {
    if (index[k] < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": the vertex element has no scalar property \"", std::string(1, "xyz"[k]), "\""));
    }
  }
  return index;
}

// What to reserve for the vertex element: its count, but no more items than
// the data could hold (an item takes at least one byte), so that a header
// claiming 10^12 vertices reads to its "truncated" error instead of failing
// to allocate.
int64_t ReservableVertices(const PlyElement& element, const std::string& bytes, const PlyHeader& header) {
  return std::min<int64_t>(element.count, static_cast<int64_t>(bytes.size() - header.data_offset) + 1);
}

absl::StatusOr<std::vector<float>> ReadPlyAscii(const std::string& bytes, const PlyHeader& header,
                                                const std::string& path) {
  std::vector<absl::string_view> lines = Lines(absl::string_view(bytes).substr(header.data_offset));
  size_t next = 0;
  int64_t line_number = header.data_line - 1;
  std::vector<float> points;
  for (const PlyElement& element : header.elements) {
    std::array<int, 3> xyz = {-1, -1, -1};
    if (element.name == "vertex") {
      MP_ASSIGN_OR_RETURN(xyz, VertexXyz(element, path));
      points.reserve(ReservableVertices(element, bytes, header) * 3);
    }
    for (int64_t item = 0; item < element.count; ++item) {
      // One item per line; blank lines between items are tolerated.
      absl::string_view line;
      do {
        if (next >= lines.size()) {
          return absl::InvalidArgumentError(absl::StrCat(path, ": the file ends after ", item, " of ", element.count,
                                                         " ", element.name, " lines (truncated?)"));
        }
        line = absl::StripAsciiWhitespace(lines[next++]);
        ++line_number;
      } while (line.empty());
      const std::string where = absl::StrCat(path, ":", line_number);
      std::vector<absl::string_view> tokens = absl::StrSplit(line, absl::ByAnyChar(" \t"), absl::SkipEmpty());
      size_t t = 0;
      float point[3] = {0, 0, 0};
      for (int p = 0; p < static_cast<int>(element.properties.size()); ++p) {
        const PlyProperty& property = element.properties[p];
        int64_t values = 1;
        if (!property.count_type.empty()) {
          if (t >= tokens.size() || !absl::SimpleAtoi(tokens[t++], &values) || values < 0) {
            return absl::InvalidArgumentError(absl::StrCat(where, ": ", element.name, " ", item, ": property \"",
                                                           property.name, "\": expected a list length"));
          }
        }
        for (int64_t v = 0; v < values; ++v, ++t) {
          double value = 0;
          if (t >= tokens.size() || !absl::SimpleAtod(tokens[t], &value)) {
            return absl::InvalidArgumentError(absl::StrCat(where, ": ", element.name, " ", item, ": property \"",
                                                           property.name, "\": expected a number",
                                                           t < tokens.size() ? absl::StrCat(", got \"", tokens[t], "\"")
                                                                             : std::string(", the line ends")));
          }
          for (int k = 0; k < 3; ++k) {
            if (p == xyz[k]) point[k] = static_cast<float>(value);
          }
        }
      }
      if (element.name == "vertex") {
        MP_RETURN_IF_ERROR(CheckPointFinite(point, absl::StrCat(where, ": vertex ", item)));
        points.insert(points.end(), point, point + 3);
      }
    }
    if (element.name == "vertex") break;  // Later elements (faces, ...) are not needed.
  }
  return points;
}

absl::StatusOr<std::vector<float>> ReadPlyBinary(const std::string& bytes, const PlyHeader& header,
                                                 const std::string& path) {
  const bool big = header.format == PlyFormat::kBinaryBig;
  size_t pos = header.data_offset;
  std::vector<float> points;
  for (const PlyElement& element : header.elements) {
    std::array<int, 3> xyz = {-1, -1, -1};
    if (element.name == "vertex") {
      MP_ASSIGN_OR_RETURN(xyz, VertexXyz(element, path));
      points.reserve(ReservableVertices(element, bytes, header) * 3);
    }
    auto truncated = [&](int64_t item) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": the binary data ends in ", element.name, " ", item,
                                                     " of ", element.count, " (truncated?)"));
    };
    for (int64_t item = 0; item < element.count; ++item) {
      float point[3] = {0, 0, 0};
      for (int p = 0; p < static_cast<int>(element.properties.size()); ++p) {
        const PlyProperty& property = element.properties[p];
        int64_t values = 1;
        if (!property.count_type.empty()) {
          const int size = PlyTypeSize(property.count_type);
          if (pos + size > bytes.size()) return truncated(item);
          values = static_cast<int64_t>(ReadBinaryScalar(bytes.data() + pos, property.count_type, big));
          pos += size;
        }
        const int size = PlyTypeSize(property.type);
        if (values < 0 || pos + values * size > bytes.size()) return truncated(item);
        if (property.count_type.empty()) {
          for (int k = 0; k < 3; ++k) {
            if (p == xyz[k]) point[k] = static_cast<float>(ReadBinaryScalar(bytes.data() + pos, property.type, big));
          }
        }
        pos += values * size;
      }
      if (element.name == "vertex") {
        MP_RETURN_IF_ERROR(CheckPointFinite(point, absl::StrCat(path, ": vertex ", item)));
        points.insert(points.end(), point, point + 3);
      }
    }
    if (element.name == "vertex") break;
  }
  return points;
}

// ---- Sequences ----

absl::Status CheckTimestamps(const std::vector<PointCloudFrame>& frames,
                             const std::function<std::string(size_t)>& frame_name) {
  for (size_t f = 0; f < frames.size(); ++f) {
    if (!std::isfinite(frames[f].timestamp_s)) {
      return absl::InvalidArgumentError(absl::StrCat(frame_name(f), ": the timestamp is not a finite number"));
    }
    if (f > 0 && !(frames[f].timestamp_s > frames[f - 1].timestamp_s)) {
      return absl::InvalidArgumentError(absl::StrCat(frame_name(f), ": timestamp ", frames[f].timestamp_s,
                                                     " s is not after ", frame_name(f - 1), "'s ",
                                                     frames[f - 1].timestamp_s, " s"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<PointCloudFrame>> ReadPointCloudNpz(const std::string& path,
                                                               const PointCloudReadOptions& options) {
  MP_ASSIGN_OR_RETURN(NpzArchive archive, ReadNpz(path));
  MP_ASSIGN_OR_RETURN(const NpyArray* points_array, archive.Get("points"));
  const std::string points_name = path + ":points";
  MP_ASSIGN_OR_RETURN(std::vector<double> values, NpyToDoubles(*points_array, points_name));
  const std::vector<int64_t>& shape = points_array->shape;
  std::vector<int64_t> counts;
  if (const NpyArray* counts_array = archive.Find("counts")) {
    if (shape.size() != 2 || shape[1] != 3) {
      return absl::InvalidArgumentError(
          absl::StrCat(points_name, ": with \"counts\" expected [N, 3], got ", points_array->ShapeString()));
    }
    MP_ASSIGN_OR_RETURN(counts, NpyToInt64s(*counts_array, path + ":counts"));
    int64_t total = 0;
    for (size_t f = 0; f < counts.size(); ++f) {
      if (counts[f] < 1) {
        return absl::InvalidArgumentError(
            absl::StrCat(path, ":counts[", f, "] = ", counts[f], ": every frame needs at least one point"));
      }
      // Checked before adding, so a sum past int64 cannot wrap around to
      // the row count.
      if (counts[f] > shape[0] - total) {
        return absl::InvalidArgumentError(absl::StrCat(path, ":counts: frames 0-", f, " claim more points than the ",
                                                       shape[0], " rows of points"));
      }
      total += counts[f];
    }
    if (total != shape[0]) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ":counts: sum to ", total, " points but points holds ", shape[0], " rows"));
    }
  } else {
    if (shape.size() != 3 || shape[2] != 3) {
      return absl::InvalidArgumentError(absl::StrCat(points_name, ": expected [F, P, 3] (or [N, 3] with counts [F]), got ",
                                                     points_array->ShapeString()));
    }
    if (shape[1] < 1) return absl::InvalidArgumentError(absl::StrCat(points_name, ": frames hold no points (P = 0)"));
    counts.assign(shape[0], shape[1]);
  }
  if (counts.empty()) return absl::InvalidArgumentError(absl::StrCat(points_name, ": no frames"));
  std::vector<PointCloudFrame> frames(counts.size());
  int64_t row = 0;
  for (size_t f = 0; f < counts.size(); ++f) {
    frames[f].points_m.resize(counts[f] * 3);
    for (int64_t p = 0; p < counts[f]; ++p, ++row) {
      float* xyz = frames[f].points_m.data() + 3 * p;
      for (int k = 0; k < 3; ++k) xyz[k] = static_cast<float>(values[3 * row + k]);
      MP_RETURN_IF_ERROR(CheckPointFinite(xyz, absl::StrCat(points_name, ": frame ", f, " point ", p)));
    }
  }
  if (const NpyArray* t = archive.Find("timestamps")) {
    MP_ASSIGN_OR_RETURN(std::vector<double> times, NpyToDoubles(*t, path + ":timestamps"));
    if (times.size() != frames.size()) {
      return absl::InvalidArgumentError(absl::StrCat(path, ":timestamps: ", times.size(), " values for ",
                                                     frames.size(), " frames"));
    }
    for (size_t f = 0; f < frames.size(); ++f) frames[f].timestamp_s = times[f];
  } else if (options.input_fps > 0) {
    for (size_t f = 0; f < frames.size(); ++f) frames[f].timestamp_s = f / options.input_fps;
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": no \"timestamps\" array; add one or give the frame rate (--input-fps)"));
  }
  MP_RETURN_IF_ERROR(
      CheckTimestamps(frames, [&](size_t f) { return absl::StrCat(path, ":timestamps[", f, "]"); }));
  return frames;
}

// timestamps.txt: "name seconds" per line -> seconds by name (as written).
struct TimestampLine {
  double seconds = 0;
  int64_t line = 0;
  bool used = false;
};

absl::StatusOr<std::map<std::string, TimestampLine>> ReadTimestampsFile(const std::string& path) {
  MP_ASSIGN_OR_RETURN(std::string text, ReadTextFile(path));
  std::map<std::string, TimestampLine> out;
  MP_RETURN_IF_ERROR(ForEachDataLine(text, path, [&](const DataLine& line) -> absl::Status {
    double seconds = 0;
    if (line.fields.size() != 2 || !absl::SimpleAtod(line.fields[1], &seconds)) {
      return absl::InvalidArgumentError(
          absl::StrCat(line.where, ": expected \"NAME SECONDS\", got \"", line.text, "\""));
    }
    if (!std::isfinite(seconds)) return absl::InvalidArgumentError(absl::StrCat(line.where, ": seconds not finite"));
    auto [it, inserted] = out.emplace(std::string(line.fields[0]), TimestampLine{seconds, line.number});
    if (!inserted) {
      return absl::InvalidArgumentError(
          absl::StrCat(line.where, ": \"", line.fields[0], "\" listed again (first on line ", it->second.line, ")"));
    }
    return absl::OkStatus();
  }));
  return out;
}

absl::StatusOr<std::vector<PointCloudFrame>> ReadPointCloudFolder(const std::string& dir,
                                                                  const PointCloudReadOptions& options) {
  std::vector<fs::path> files;
  std::error_code error;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, error)) {
    const std::string ext = Extension(entry.path().string());
    if (entry.is_regular_file() && (ext == "ply" || ext == "xyz")) files.push_back(entry.path());
  }
  if (error) return absl::NotFoundError(absl::StrCat(dir, ": cannot list the folder: ", error.message()));
  if (files.empty()) return absl::InvalidArgumentError(absl::StrCat(dir, ": no .ply or .xyz files"));
  std::sort(files.begin(), files.end(),
            [](const fs::path& a, const fs::path& b) { return a.filename().string() < b.filename().string(); });
  std::vector<PointCloudFrame> frames(files.size());
  for (size_t f = 0; f < files.size(); ++f) {
    const std::string file = files[f].string();
    MP_ASSIGN_OR_RETURN(frames[f].points_m,
                        Extension(file) == "ply" ? ReadPlyPoints(file) : ReadXyzPoints(file));
  }
  const std::string timestamps_path = (fs::path(dir) / kTimestampsFile).string();
  if (fs::exists(timestamps_path)) {
    MP_ASSIGN_OR_RETURN(auto by_name, ReadTimestampsFile(timestamps_path));
    for (size_t f = 0; f < files.size(); ++f) {
      auto by_file_name = by_name.find(files[f].filename().string());
      auto by_stem = by_name.find(files[f].stem().string());
      if (by_file_name != by_name.end() && by_stem != by_name.end()) {
        const auto& later = by_file_name->second.line > by_stem->second.line ? *by_file_name : *by_stem;
        const auto& earlier = by_file_name->second.line > by_stem->second.line ? *by_stem : *by_file_name;
        return absl::InvalidArgumentError(absl::StrCat(timestamps_path, ":", later.second.line, ": \"", later.first,
                                                       "\" listed again (first on line ", earlier.second.line,
                                                       " as \"", earlier.first, "\")"));
      }
      auto it = by_file_name != by_name.end() ? by_file_name : by_stem;
      if (it == by_name.end()) {
        return absl::InvalidArgumentError(
            absl::StrCat(files[f].string(), ": no line for it in ", timestamps_path));
      }
      frames[f].timestamp_s = it->second.seconds;
      it->second.used = true;
    }
    for (const auto& [name, entry] : by_name) {
      if (!entry.used) {
        return absl::InvalidArgumentError(absl::StrCat(timestamps_path, ":", entry.line, ": \"", name,
                                                       "\" is not a .ply or .xyz file in ", dir));
      }
    }
  } else if (options.input_fps > 0) {
    for (size_t f = 0; f < frames.size(); ++f) frames[f].timestamp_s = f / options.input_fps;
  } else {
    return absl::InvalidArgumentError(absl::StrCat(dir, ": no ", kTimestampsFile,
                                                   " (\"name seconds\" per file); add one or give the frame rate "
                                                   "(--input-fps)"));
  }
  MP_RETURN_IF_ERROR(CheckTimestamps(frames, [&](size_t f) { return files[f].string(); }));
  return frames;
}

}  // namespace

absl::StatusOr<std::vector<float>> ReadPlyPoints(const std::string& path) {
  MP_ASSIGN_OR_RETURN(std::string bytes, ReadTextFile(path));
  MP_ASSIGN_OR_RETURN(PlyHeader header, ParsePlyHeader(bytes, path));
  if (std::none_of(header.elements.begin(), header.elements.end(),
                   [](const PlyElement& e) { return e.name == "vertex"; })) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": no vertex element"));
  }
  MP_ASSIGN_OR_RETURN(std::vector<float> points, header.format == PlyFormat::kAscii
                                                     ? ReadPlyAscii(bytes, header, path)
                                                     : ReadPlyBinary(bytes, header, path));
  if (points.empty()) return absl::InvalidArgumentError(absl::StrCat(path, ": no vertices (an empty frame)"));
  return points;
}

absl::StatusOr<std::vector<float>> ReadXyzPoints(const std::string& path) {
  MP_ASSIGN_OR_RETURN(std::string text, ReadTextFile(path));
  std::vector<float> points;
  MP_RETURN_IF_ERROR(ForEachDataLine(text, path, [&](const DataLine& line) -> absl::Status {
    float xyz[3];
    for (int k = 0; k < 3; ++k) {
      double value = 0;
      if (k >= static_cast<int>(line.fields.size()) || !absl::SimpleAtod(line.fields[k], &value)) {
        return absl::InvalidArgumentError(absl::StrCat(line.where, ": expected \"x y z\", got \"", line.text, "\""));
      }
      xyz[k] = static_cast<float>(value);
    }
    MP_RETURN_IF_ERROR(CheckPointFinite(xyz, line.where));
    points.insert(points.end(), xyz, xyz + 3);
    return absl::OkStatus();
  }));
  if (points.empty()) return absl::InvalidArgumentError(absl::StrCat(path, ": no points (an empty frame)"));
  return points;
}

absl::StatusOr<std::vector<PointCloudFrame>> ReadPointClouds(const std::string& path,
                                                             const PointCloudReadOptions& options) {
  if (!(options.input_fps >= 0) || !std::isfinite(options.input_fps)) {
    return absl::InvalidArgumentError(absl::StrCat("input fps ", options.input_fps, ": must be >= 0"));
  }
  std::error_code error;
  if (fs::is_directory(path, error)) return ReadPointCloudFolder(path, options);
  if (!fs::exists(path, error)) return absl::NotFoundError(absl::StrCat(path, ": no such file or folder"));
  if (Extension(path) == "npz") return ReadPointCloudNpz(path, options);
  return absl::InvalidArgumentError(
      absl::StrCat(path, ": expected an .npz file or a folder of .ply / .xyz files (one per frame)"));
}

absl::Status WritePointCloudsNpz(const std::string& path, const std::vector<PointCloudFrame>& frames) {
  if (frames.empty()) return absl::InvalidArgumentError(absl::StrCat(path, ": no frames to write"));
  std::vector<float> points;
  std::vector<int64_t> counts;
  std::vector<double> times;
  for (const PointCloudFrame& frame : frames) {
    points.insert(points.end(), frame.points_m.begin(), frame.points_m.end());
    counts.push_back(frame.num_points());
    times.push_back(frame.timestamp_s);
  }
  const bool dense = std::all_of(counts.begin(), counts.end(), [&](int64_t c) { return c == counts.front(); });
  const int64_t f = static_cast<int64_t>(frames.size());
  std::map<std::string, NpyArray> arrays;
  arrays["timestamps"] = NpyArray::FromFloat64({f}, times.data());
  if (dense) {
    arrays["points"] = NpyArray::FromFloat32({f, counts.front(), 3}, points.data());
  } else {
    arrays["points"] = NpyArray::FromFloat32({static_cast<int64_t>(points.size() / 3), 3}, points.data());
    arrays["counts"] = NpyArray::FromInt64({f}, counts.data());
  }
  return WriteNpz(path, arrays);
}

}  // namespace motionprior::io
