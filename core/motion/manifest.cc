#include "core/motion/manifest.h"

#include <fstream>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/motion/text_input.h"
#include "core/util/status_macros.h"

namespace motionprior::motion {
namespace {

// Splits CSV text into records of fields; quoted fields may hold commas,
// doubled quotes and newlines.
absl::StatusOr<std::vector<std::pair<int64_t, std::vector<std::string>>>> SplitCsv(absl::string_view text,
                                                                                    absl::string_view source) {
  std::vector<std::pair<int64_t, std::vector<std::string>>> records;
  std::vector<std::string> fields;
  std::string field;
  bool quoted = false, any = false;
  int64_t line = 1, record_line = 1;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < text.size() && text[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        if (c == '\n') ++line;
        field += c;
      }
      continue;
    }
    if (c == '"') {
      quoted = true;
      any = true;
    } else if (c == ',') {
      fields.push_back(std::move(field));
      field.clear();
      any = true;
    } else if (c == '\n' || c == '\r') {
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      if (any || !field.empty()) {
        fields.push_back(std::move(field));
        records.emplace_back(record_line, std::move(fields));
      }
      fields.clear();
      field.clear();
      any = false;
      ++line;
      record_line = line;
    } else {
      field += c;
    }
  }
  if (quoted) return absl::InvalidArgumentError(absl::StrCat(source, ":", record_line, ": unterminated quote"));
  if (any || !field.empty()) {
    fields.push_back(std::move(field));
    records.emplace_back(record_line, std::move(fields));
  }
  return records;
}

}  // namespace

std::string ManifestRow::SubjectKey() const { return dataset.empty() ? subject : absl::StrCat(dataset, ":", subject); }

absl::StatusOr<std::vector<ManifestRow>> ParseManifest(absl::string_view text, absl::string_view source) {
  MP_ASSIGN_OR_RETURN(auto records, SplitCsv(text, source));
  if (records.empty()) return absl::InvalidArgumentError(absl::StrCat(source, ": empty manifest"));
  std::vector<std::string> header = records[0].second;
  for (std::string& h : header) h = std::string(absl::StripAsciiWhitespace(h));
  for (const char* required : {"path", "rig", "subject"}) {
    if (std::find(header.begin(), header.end(), required) == header.end()) {
      return absl::InvalidArgumentError(absl::StrCat(source, ":1: the header has no '", required, "' column (has ",
                                                     absl::StrJoin(header, ", "), ")"));
    }
  }
  std::vector<ManifestRow> rows;
  for (size_t r = 1; r < records.size(); ++r) {
    const auto& [line, fields] = records[r];
    if (fields.size() != header.size()) {
      return absl::InvalidArgumentError(absl::StrCat(source, ":", line, ": ", fields.size(), " fields, the header has ",
                                                     header.size()));
    }
    ManifestRow row;
    row.line = line;
    for (size_t i = 0; i < header.size(); ++i) row.fields[header[i]] = fields[i];
    auto get = [&](const char* key) {
      auto it = row.fields.find(key);
      return it == row.fields.end() ? std::string() : std::string(absl::StripAsciiWhitespace(it->second));
    };
    row.path = get("path");
    row.format = get("format");
    row.dataset = get("dataset");
    row.rig = get("rig");
    row.subject = get("subject");
    row.take = get("take");
    row.description = get("description");
    row.same_take_as = get("same_take_as");
    if (row.path.empty() || row.rig.empty() || row.subject.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(source, ":", line, ": path, rig and subject must not be empty"));
    }
    const std::string fps = get("fps");
    if (!fps.empty() && (!ParseFiniteDouble(fps, &row.fps) || row.fps < 0)) {
      return absl::InvalidArgumentError(absl::StrCat(source, ":", line, ": fps '", fps, "' is not a number >= 0"));
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

absl::StatusOr<std::vector<ManifestRow>> ReadManifest(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open manifest"));
  std::stringstream buffer;
  buffer << in.rdbuf();
  return ParseManifest(buffer.str(), path);
}

}  // namespace motionprior::motion
