#include "client/cli/motion_files.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "core/io/npy_values.h"
#include "core/io/npz.h"
#include "core/io/plain_files.h"
#include "core/util/status_macros.h"

namespace motionprior::cli {
namespace {

using client::FloatArray;
using client::RotationFormat;
using nlohmann::json;

constexpr int kJoints = 20;

absl::StatusOr<FloatArray> NpyToFloatArray(const io::NpyArray& a, const std::string& what) {
  MP_ASSIGN_OR_RETURN(std::vector<double> v, io::NpyToDoubles(a, what));
  return FloatArray{a.shape, std::vector<float>(v.begin(), v.end())};
}

io::NpyArray FloatArrayToNpy(const FloatArray& a) { return io::NpyArray::FromFloat32(a.shape, a.values.data()); }

io::NpyArray VectorToNpy(const std::vector<float>& v) {
  return io::NpyArray::FromFloat32({static_cast<int64_t>(v.size())}, v.data());
}

io::NpyArray ScalarToNpy(double v) { return io::NpyArray::FromFloat64({1}, &v); }

absl::Status NeedFinite(const std::vector<double>& v, const std::string& what) {
  for (size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) return absl::InvalidArgumentError(absl::StrCat(what, "[", i, "]: not a finite number"));
  }
  return absl::OkStatus();
}

// Rotation format from the trailing dimensions: [.., 6], [.., 3] or [.., 3, 3].
absl::StatusOr<RotationFormat> FormatFromShape(const std::vector<int64_t>& shape, const std::string& what) {
  if (shape.size() == 3 && shape[2] == 6) return RotationFormat::kSixD;
  if (shape.size() == 3 && shape[2] == 3) return RotationFormat::kAxisAngle;
  if (shape.size() == 4 && shape[2] == 3 && shape[3] == 3) return RotationFormat::kMatrix;
  return absl::InvalidArgumentError(absl::StrCat(what, ": expected rotations [T, 20, 6], [T, 20, 3] or [T, 20, 3, 3]"));
}

std::vector<double> UniformTimes(int64_t frames, double fps) {
  std::vector<double> t(frames);
  for (int64_t i = 0; i < frames; ++i) t[i] = i / fps;
  return t;
}

absl::StatusOr<client::PoseSequence> ReadMotionNpz(const std::string& path) {
  MP_ASSIGN_OR_RETURN(io::NpzArchive archive, io::ReadNpz(path));
  client::PoseSequence s;
  MP_ASSIGN_OR_RETURN(const io::NpyArray* rotations, archive.Get("rotations"));
  MP_ASSIGN_OR_RETURN(s.rotations, NpyToFloatArray(*rotations, path + ":rotations"));
  MP_ASSIGN_OR_RETURN(s.rotation_format, FormatFromShape(s.rotations.shape, path + ":rotations"));
  MP_ASSIGN_OR_RETURN(const io::NpyArray* translation, archive.Get("translation"));
  MP_ASSIGN_OR_RETURN(s.translation_m, NpyToFloatArray(*translation, path + ":translation"));
  if (const io::NpyArray* fps = archive.Find("fps")) {
    MP_ASSIGN_OR_RETURN(std::vector<double> f, io::NpyToDoubles(*fps, path + ":fps"));
    if (!f.empty()) s.fps = f[0];
  }
  if (const io::NpyArray* t = archive.Find("timestamps")) {
    MP_ASSIGN_OR_RETURN(s.timestamps_s, io::NpyToDoubles(*t, path + ":timestamps"));
  } else if (s.fps > 0) {
    s.timestamps_s = UniformTimes(s.rotations.shape[0], s.fps);
  } else {
    return absl::InvalidArgumentError(absl::StrCat(path, ": needs \"timestamps\" or \"fps\""));
  }
  if (const io::NpyArray* betas = archive.Find("betas")) {
    MP_ASSIGN_OR_RETURN(std::vector<double> b, io::NpyToDoubles(*betas, path + ":betas"));
    s.betas.assign(b.begin(), b.end());
  }
  if (const io::NpyArray* name = archive.Find("name")) s.name = name->StringAt(0);
  return s;
}

// A motion's arrays nest at most four deep ([T, 20, 3, 3] matrices); deeper
// input is refused before the recursion could exhaust the stack.
constexpr size_t kMaxArrayDepth = 4;

absl::Status Flatten(const json& value, std::vector<double>* out, std::vector<int64_t>* shape, size_t depth,
                     const std::string& where) {
  if (!value.is_array()) {
    out->push_back(value.is_number() ? value.get<double>() : NAN);
    return absl::OkStatus();
  }
  if (depth >= kMaxArrayDepth) {
    return absl::InvalidArgumentError(absl::StrCat(where, ": arrays nest deeper than ", kMaxArrayDepth, " levels"));
  }
  if (shape->size() <= depth) shape->push_back(static_cast<int64_t>(value.size()));
  for (const json& v : value) MP_RETURN_IF_ERROR(Flatten(v, out, shape, depth + 1, where));
  return absl::OkStatus();
}

absl::StatusOr<std::vector<double>> JsonNumbers(const json& root, const char* key, const std::string& path,
                                                std::vector<int64_t>* shape = nullptr) {
  auto it = root.find(key);
  if (it == root.end()) return absl::InvalidArgumentError(absl::StrCat(path, ": missing \"", key, "\""));
  std::vector<double> out;
  std::vector<int64_t> s;
  const std::string where = absl::StrCat(path, ":", key);
  MP_RETURN_IF_ERROR(Flatten(*it, &out, &s, 0, where));
  MP_RETURN_IF_ERROR(NeedFinite(out, where));
  if (shape != nullptr) *shape = s;
  return out;
}

// Optional scalar fields. nlohmann's value(key, fallback) throws (and the CLI
// aborted) when the key holds another type, e.g. "fps": "30": these name
// the field and the type expected instead.
absl::StatusOr<std::string> OptionalString(const json& root, const char* key, std::string fallback,
                                           const std::string& path) {
  auto it = root.find(key);
  if (it == root.end() || it->is_null()) return fallback;
  if (!it->is_string()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": \"", key, "\" must be a string, got ", it->type_name()));
  }
  return it->get<std::string>();
}

absl::StatusOr<double> OptionalNumber(const json& root, const char* key, double fallback, const std::string& path) {
  auto it = root.find(key);
  if (it == root.end() || it->is_null()) return fallback;
  if (!it->is_number()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": \"", key, "\" must be a number, got ", it->type_name()));
  }
  const double value = it->get<double>();
  if (!std::isfinite(value)) return absl::InvalidArgumentError(absl::StrCat(path, ": \"", key, "\" is not finite"));
  return value;
}

absl::StatusOr<std::vector<float>> OptionalNumbers(const json& root, const char* key, const std::string& path) {
  if (!root.contains(key) || root.at(key).is_null()) return std::vector<float>{};
  MP_ASSIGN_OR_RETURN(std::vector<double> values, JsonNumbers(root, key, path));
  return std::vector<float>(values.begin(), values.end());
}

absl::StatusOr<json> ReadJson(const std::string& path) {
  MP_ASSIGN_OR_RETURN(std::string text, io::ReadTextFile(path));
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": not valid JSON: ", e.what()));
  }
}

absl::StatusOr<client::PoseSequence> ReadMotionJson(const std::string& path) {
  MP_ASSIGN_OR_RETURN(json root, ReadJson(path));
  if (!root.is_object()) return absl::InvalidArgumentError(absl::StrCat(path, ": expected a JSON object"));
  client::PoseSequence s;
  MP_ASSIGN_OR_RETURN(const std::string format, OptionalString(root, "rotation_format", "6d", path));
  MP_ASSIGN_OR_RETURN(s.rotation_format, client::ParseRotationFormat(format));
  MP_ASSIGN_OR_RETURN(std::vector<double> r, JsonNumbers(root, "rotations", path));
  MP_ASSIGN_OR_RETURN(std::vector<double> tr, JsonNumbers(root, "translation", path));
  const int64_t width = client::RotationWidth(s.rotation_format);
  const int64_t frames = static_cast<int64_t>(tr.size() / 3);
  if (static_cast<int64_t>(r.size()) != frames * kJoints * width || tr.size() % 3 != 0) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", tr.size(), " translation numbers and ", r.size(),
                                                   " rotation numbers do not make T x 3 and T x 20 x ", width));
  }
  s.rotations.shape = s.rotation_format == RotationFormat::kMatrix ? std::vector<int64_t>{frames, kJoints, 3, 3}
                                                                   : std::vector<int64_t>{frames, kJoints, width};
  s.rotations.values.assign(r.begin(), r.end());
  s.translation_m = {{frames, 3}, std::vector<float>(tr.begin(), tr.end())};
  MP_ASSIGN_OR_RETURN(s.fps, OptionalNumber(root, "fps", 0.0, path));
  if (root.contains("timestamps")) {
    MP_ASSIGN_OR_RETURN(s.timestamps_s, JsonNumbers(root, "timestamps", path));
  } else if (s.fps > 0) {
    s.timestamps_s = UniformTimes(frames, s.fps);
  } else {
    return absl::InvalidArgumentError(absl::StrCat(path, ": needs \"timestamps\" or \"fps\""));
  }
  MP_ASSIGN_OR_RETURN(s.betas, OptionalNumbers(root, "betas", path));
  MP_ASSIGN_OR_RETURN(s.name, OptionalString(root, "name", path, path));
  return s;
}

absl::StatusOr<client::PoseSequence> ReadMotionCsv(const std::string& path) {
  MP_ASSIGN_OR_RETURN(std::string text, io::ReadTextFile(path));
  client::PoseSequence s;
  s.name = path;
  int64_t columns = -1, line_number = 0;
  bool header = true;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line[0] == '#') continue;
    if (header) {  // The first non-comment line names the columns.
      header = false;
      continue;
    }
    std::vector<absl::string_view> cells = absl::StrSplit(line, ',');
    if (columns < 0) {
      columns = static_cast<int64_t>(cells.size());
      const int64_t width = (columns - 4) / kJoints;
      if ((columns - 4) % kJoints != 0 || (width != 6 && width != 3 && width != 9)) {
        return absl::InvalidArgumentError(absl::StrCat(path, ":", line_number, ": ", columns,
                                                       " columns; expected 4 + 20 x (6, 3 or 9)"));
      }
      s.rotation_format = width == 6 ? RotationFormat::kSixD
                          : width == 3 ? RotationFormat::kAxisAngle
                                       : RotationFormat::kMatrix;
    }
    if (static_cast<int64_t>(cells.size()) != columns) {
      return absl::InvalidArgumentError(absl::StrCat(path, ":", line_number, ": ", cells.size(), " columns, expected ",
                                                     columns));
    }
    std::vector<double> v(cells.size());
    for (size_t i = 0; i < cells.size(); ++i) {
      if (!absl::SimpleAtod(absl::StripAsciiWhitespace(cells[i]), &v[i]) || !std::isfinite(v[i])) {
        return absl::InvalidArgumentError(absl::StrCat(path, ":", line_number, ": column ", i + 1, " (\"", cells[i],
                                                       "\") is not a finite number"));
      }
    }
    s.timestamps_s.push_back(v[0]);
    for (int i = 1; i < 4; ++i) s.translation_m.values.push_back(static_cast<float>(v[i]));
    for (size_t i = 4; i < v.size(); ++i) s.rotations.values.push_back(static_cast<float>(v[i]));
  }
  const int64_t frames = static_cast<int64_t>(s.timestamps_s.size());
  if (frames == 0) return absl::InvalidArgumentError(absl::StrCat(path, ": no frames"));
  s.translation_m.shape = {frames, 3};
  const int64_t width = client::RotationWidth(s.rotation_format);
  s.rotations.shape = width == 9 ? std::vector<int64_t>{frames, kJoints, 3, 3}
                                 : std::vector<int64_t>{frames, kJoints, width};
  return s;
}

json ArrayJson(const FloatArray& a) { return json{{"shape", a.shape}, {"values", a.values}}; }

absl::StatusOr<FloatArray> ArrayFromJson(const json& root, const char* key, const std::string& path) {
  auto it = root.find(key);
  if (it == root.end() || !it->is_object()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": missing \"", key, "\" {shape, values}"));
  }
  try {
    return FloatArray{(*it).at("shape").get<std::vector<int64_t>>(), (*it).at("values").get<std::vector<float>>()};
  } catch (const json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": \"", key, "\": ", e.what()));
  }
}

}  // namespace

absl::StatusOr<client::PoseSequence> ReadMotionFile(const std::string& path) {
  if (!std::filesystem::exists(path)) return absl::NotFoundError(absl::StrCat(path, ": no such file"));
  const std::string ext = io::Extension(path);
  if (ext == "npz") return ReadMotionNpz(path);
  if (ext == "json") return ReadMotionJson(path);
  if (ext == "csv") return ReadMotionCsv(path);
  return absl::InvalidArgumentError(absl::StrCat(path, ": unknown motion format \".", ext,
                                                 "\" (npz, json or csv; for BVH / AMC / AMASS use "
                                                 "motionprior-encode-file)"));
}

json LatentsToJson(const client::Latents& l) {
  return json{{"z", ArrayJson(l.z)},          {"mu", ArrayJson(l.mu)},
              {"sigma", ArrayJson(l.sigma)},  {"betas", l.betas},
              {"origin_m", l.origin_m},       {"duration_s", l.duration_s},
              {"start_time_s", l.start_time_s}, {"heading_rad", l.heading_rad},
              {"model_version", l.model_version}};
}

absl::Status WriteLatentsFile(const std::string& path, const client::Latents& l) {
  const std::string ext = io::Extension(path);
  if (ext == "json") return io::WriteTextFile(path, LatentsToJson(l).dump(1) + "\n");
  if (ext != "npz") return absl::InvalidArgumentError(absl::StrCat(path, ": latents are written as .npz or .json"));
  std::map<std::string, io::NpyArray> arrays = {
      {"z", FloatArrayToNpy(l.z)},
      {"betas", VectorToNpy(l.betas)},
      {"origin_m", VectorToNpy(l.origin_m)},
      {"duration_s", ScalarToNpy(l.duration_s)},
      {"start_time_s", ScalarToNpy(l.start_time_s)},
      {"heading_rad", ScalarToNpy(l.heading_rad)},
      {"model_version", io::NpyArray::FromString(l.model_version)}};
  if (!l.mu.values.empty()) arrays["mu"] = FloatArrayToNpy(l.mu);
  if (!l.sigma.values.empty()) arrays["sigma"] = FloatArrayToNpy(l.sigma);
  return io::WriteNpz(path, arrays);
}

absl::StatusOr<client::Latents> ReadLatentsFile(const std::string& path) {
  if (!std::filesystem::exists(path)) return absl::NotFoundError(absl::StrCat(path, ": no such file"));
  client::Latents l;
  const std::string ext = io::Extension(path);
  if (ext == "json") {
    MP_ASSIGN_OR_RETURN(json root, ReadJson(path));
    if (!root.is_object()) return absl::InvalidArgumentError(absl::StrCat(path, ": expected a JSON object"));
    MP_ASSIGN_OR_RETURN(l.z, ArrayFromJson(root, "z", path));
    MP_ASSIGN_OR_RETURN(l.betas, OptionalNumbers(root, "betas", path));
    MP_ASSIGN_OR_RETURN(l.origin_m, OptionalNumbers(root, "origin_m", path));
    if (!root.contains("duration_s")) return absl::InvalidArgumentError(absl::StrCat(path, ": missing \"duration_s\""));
    MP_ASSIGN_OR_RETURN(l.duration_s, OptionalNumber(root, "duration_s", 0.0, path));
    MP_ASSIGN_OR_RETURN(l.start_time_s, OptionalNumber(root, "start_time_s", 0.0, path));
    MP_ASSIGN_OR_RETURN(l.heading_rad, OptionalNumber(root, "heading_rad", 0.0, path));
    MP_ASSIGN_OR_RETURN(l.model_version, OptionalString(root, "model_version", "", path));
    return l;
  }
  if (ext != "npz") return absl::InvalidArgumentError(absl::StrCat(path, ": latents are read from .npz or .json"));
  MP_ASSIGN_OR_RETURN(io::NpzArchive archive, io::ReadNpz(path));
  MP_ASSIGN_OR_RETURN(const io::NpyArray* z, archive.Get("z"));
  MP_ASSIGN_OR_RETURN(l.z, NpyToFloatArray(*z, path + ":z"));
  auto vector = [&](const char* key, std::vector<float>* out) -> absl::Status {
    if (const io::NpyArray* a = archive.Find(key)) {
      MP_ASSIGN_OR_RETURN(FloatArray f, NpyToFloatArray(*a, absl::StrCat(path, ":", key)));
      *out = f.values;
    }
    return absl::OkStatus();
  };
  auto scalar = [&](const char* key, double* out) -> absl::Status {
    if (const io::NpyArray* a = archive.Find(key)) {
      MP_ASSIGN_OR_RETURN(std::vector<double> v, io::NpyToDoubles(*a, absl::StrCat(path, ":", key)));
      if (!v.empty()) *out = v[0];
    }
    return absl::OkStatus();
  };
  MP_RETURN_IF_ERROR(vector("betas", &l.betas));
  MP_RETURN_IF_ERROR(vector("origin_m", &l.origin_m));
  MP_RETURN_IF_ERROR(scalar("duration_s", &l.duration_s));
  MP_RETURN_IF_ERROR(scalar("start_time_s", &l.start_time_s));
  MP_RETURN_IF_ERROR(scalar("heading_rad", &l.heading_rad));
  if (const io::NpyArray* v = archive.Find("model_version")) l.model_version = v->StringAt(0);
  return l;
}

json DecodedToJson(const client::DecodedMotion& d) {
  json out{{"rotation_format", client::RotationFormatName(d.motion.rotation_format)},
           {"timestamps_s", d.motion.timestamps_s},
           {"rotations", ArrayJson(d.motion.rotations)},
           {"translation_m", ArrayJson(d.motion.translation_m)},
           {"betas", d.motion.betas}};
  if (!d.joints_m.values.empty()) out["joints_m"] = ArrayJson(d.joints_m);
  if (!d.vertices_m.values.empty()) out["vertices_m"] = ArrayJson(d.vertices_m);
  return out;
}

absl::Status WriteDecodedFile(const std::string& path, const client::DecodedMotion& d) {
  const std::string ext = io::Extension(path);
  if (ext == "bvh") {
    if (d.bvh.empty()) return absl::InternalError("the server returned no BVH text");
    return io::WriteTextFile(path, d.bvh);
  }
  if (ext == "json") return io::WriteTextFile(path, DecodedToJson(d).dump(1) + "\n");
  if (ext == "npz") {
    std::vector<float> t(d.motion.timestamps_s.begin(), d.motion.timestamps_s.end());
    std::map<std::string, io::NpyArray> arrays = {
        {"timestamps", VectorToNpy(t)},
        {"rotations", FloatArrayToNpy(d.motion.rotations)},
        {"translation", FloatArrayToNpy(d.motion.translation_m)},
        {"betas", VectorToNpy(d.motion.betas)},
        {"rotation_format", io::NpyArray::FromString(client::RotationFormatName(d.motion.rotation_format))}};
    if (!d.joints_m.values.empty()) arrays["joints"] = FloatArrayToNpy(d.joints_m);
    if (!d.vertices_m.values.empty()) arrays["vertices"] = FloatArrayToNpy(d.vertices_m);
    return io::WriteNpz(path, arrays);
  }
  if (ext != "csv") return absl::InvalidArgumentError(absl::StrCat(path, ": write .csv, .npz, .json or .bvh"));
  const int64_t frames = static_cast<int64_t>(d.motion.timestamps_s.size());
  const int64_t width = client::RotationWidth(d.motion.rotation_format);
  const int64_t joints_width = d.joints_m.values.empty() ? 0 : d.joints_m.NumElements() / std::max<int64_t>(frames, 1);
  std::string text = "time_s,tx_m,ty_m,tz_m";
  for (int j = 0; j < kJoints; ++j) {
    for (int k = 0; k < width; ++k) absl::StrAppend(&text, ",r", j, "_", k);
  }
  for (int64_t k = 0; k < joints_width; ++k) absl::StrAppend(&text, ",joint", k / 3, "_", std::string(1, "xyz"[k % 3]), "_m");
  text += "\n";
  for (int64_t f = 0; f < frames; ++f) {
    absl::StrAppend(&text, d.motion.timestamps_s[f]);
    for (int k = 0; k < 3; ++k) absl::StrAppend(&text, ",", d.motion.translation_m.values[3 * f + k]);
    for (int64_t k = 0; k < kJoints * width; ++k) {
      absl::StrAppend(&text, ",", d.motion.rotations.values[f * kJoints * width + k]);
    }
    for (int64_t k = 0; k < joints_width; ++k) absl::StrAppend(&text, ",", d.joints_m.values[f * joints_width + k]);
    text += "\n";
  }
  return io::WriteTextFile(path, text);
}

absl::StatusOr<std::vector<double>> ParseTimestamps(const std::string& text, const std::string& source) {
  std::vector<double> out;
  for (absl::string_view cell : absl::StrSplit(text, absl::ByAnyChar(",\n \t"), absl::SkipWhitespace())) {
    double v;
    if (!absl::SimpleAtod(cell, &v)) {
      return absl::InvalidArgumentError(absl::StrCat(source, ": \"", cell, "\" is not a number"));
    }
    out.push_back(v);
  }
  if (out.empty()) return absl::InvalidArgumentError(absl::StrCat(source, ": no timestamps"));
  return out;
}

json ModelInfoToJson(const client::ModelInfo& i) {
  return json{{"model_version", i.model_version},
              {"num_primitives", i.num_primitives},
              {"latent_dim", i.latent_dim},
              {"num_betas", i.num_betas},
              {"pose_joint_names", i.pose_joint_names},
              {"output_joint_names", i.output_joint_names},
              {"body_model",
               {{"name", i.body_model.name},
                {"fingerprint", i.body_model.fingerprint},
                {"num_vertices", i.body_model.num_vertices},
                {"num_joints", i.body_model.num_joints},
                {"num_betas", i.body_model.num_betas}}},
              {"limits",
               {{"max_frames", i.limits.max_frames},
                {"max_timestamps", i.limits.max_timestamps},
                {"max_vertices", i.limits.max_vertices},
                {"max_message_bytes", i.limits.max_message_bytes},
                {"max_sample_count", i.limits.max_sample_count},
                {"max_duration_s", i.limits.max_duration_s},
                {"max_refine_iterations", i.limits.max_refine_iterations},
                {"max_refine_milliseconds", i.limits.max_refine_milliseconds}}},
              {"default_refine_iterations", i.default_refine_iterations},
              {"training_step", i.training_step},
              {"validation_mpjpe_mm", i.validation_mpjpe_mm},
              {"notes", i.notes},
              {"server_version", i.server_version},
              {"sequence_prior",
               {{"version", i.sequence_prior_version},
                {"training_step", i.sequence_prior_step},
                {"validation_nll", i.sequence_prior_validation_nll}}}};
}

}  // namespace motionprior::cli
