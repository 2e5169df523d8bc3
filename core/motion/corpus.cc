#include "core/motion/corpus.h"

#include <ATen/ATen.h>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/body/smpl_skeleton.h"
#include "core/io/npy_tensor.h"
#include "core/io/npz.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::motion {
namespace {

// int16 rotations (CorpusWriteOptions::quantize_rotations): q = round(value x
// 32767), stored as the difference from the previous frame's q (the first
// frame's from 0) in 16-bit wrap-around arithmetic. Smooth motion changes
// little between frames, so the differences deflate to ~half of what q would.
constexpr double kRotationQuantum = 32767.0;

// x mod 2^16 in [-32768, 32767], as int16.
at::Tensor WrapToInt16(const at::Tensor& x) {
  return (at::remainder(x + 32768, 65536) - 32768).to(at::kShort);
}

at::Tensor QuantizeRotations(const at::Tensor& rotations) {  // [N, 20, 6] float
  const at::Tensor q = (rotations.clamp(-1.0, 1.0) * kRotationQuantum).round().to(at::kLong);
  const at::Tensor previous = at::cat({at::zeros_like(q.narrow(0, 0, 1)), q.narrow(0, 0, q.size(0) - 1)});
  return WrapToInt16(q - previous);
}

at::Tensor DequantizeRotations(const at::Tensor& differences) {  // [N, 20, 6] int16
  return WrapToInt16(differences.to(at::kLong).cumsum(0)).to(at::kFloat) / kRotationQuantum;
}

}  // namespace

const char* SplitName(Split split) {
  switch (split) {
    case Split::kTrain:
      return "train";
    case Split::kValidation:
      return "validation";
    case Split::kTest:
      return "test";
  }
  return "?";
}

absl::StatusOr<Split> ParseSplit(absl::string_view name) {
  if (name == "train") return Split::kTrain;
  if (name == "validation" || name == "val") return Split::kValidation;
  if (name == "test") return Split::kTest;
  return absl::InvalidArgumentError(absl::StrCat("unknown split '", name, "' (train, validation, test)"));
}

std::vector<int64_t> Corpus::Indices(Split split) const {
  std::vector<int64_t> out;
  for (size_t i = 0; i < info.size(); ++i) {
    if (info[i].split == split) out.push_back(static_cast<int64_t>(i));
  }
  return out;
}

std::vector<BodyMotion> Corpus::Clips(Split split) const {
  std::vector<BodyMotion> out;
  for (int64_t i : Indices(split)) out.push_back(clips[i]);
  return out;
}

absl::StatusOr<BodyMotion> Corpus::Clip(const std::string& name) const {
  for (size_t i = 0; i < info.size(); ++i) {
    if (info[i].name == name) return clips[i];
  }
  return absl::NotFoundError(absl::StrCat("no clip named \"", name, "\""));
}

double Corpus::Minutes(Split split) const {
  double seconds = 0;
  for (int64_t i : Indices(split)) {
    const BodyMotion& c = clips[i];
    // Duration including the last frame's interval, as the manifest counts it.
    seconds += c.duration() + (c.fps > 0 ? 1.0 / c.fps : 0.0);
  }
  return seconds / 60.0;
}

int64_t Corpus::Frames(Split split) const {
  int64_t frames = 0;
  for (int64_t i : Indices(split)) frames += clips[i].num_frames();
  return frames;
}

absl::Status WriteCorpus(const Corpus& corpus, const std::string& path, const CorpusWriteOptions& options) {
  if (corpus.clips.size() != corpus.info.size()) {
    return absl::InvalidArgumentError("WriteCorpus: clips and info differ in length");
  }
  if (corpus.clips.empty()) return absl::InvalidArgumentError("WriteCorpus: the corpus has no clips");
  return CatchTorchErrors("WriteCorpus", [&]() -> absl::Status {
    const int64_t num_betas = corpus.clips[0].betas.size(0);
    std::vector<at::Tensor> rotations, translation, timestamps, betas;
    std::vector<int64_t> start = {0};
    std::vector<double> fps;
    std::vector<int64_t> split;
    nlohmann::json clips = nlohmann::json::array();
    for (size_t i = 0; i < corpus.clips.size(); ++i) {
      const BodyMotion& c = corpus.clips[i];
      MP_RETURN_IF_ERROR(ValidateBodyMotion(c));
      if (c.betas.size(0) != num_betas) {
        return absl::InvalidArgumentError(
            absl::StrCat("WriteCorpus: clip ", c.name, " has ", c.betas.size(0), " betas, the first clip ", num_betas));
      }
      rotations.push_back(c.rotations.to(at::kFloat));
      translation.push_back(c.translation.to(at::kFloat));
      timestamps.push_back((c.timestamps - c.timestamps[0]).to(at::kFloat));
      betas.push_back(c.betas.to(at::kFloat));
      start.push_back(start.back() + c.num_frames());
      fps.push_back(c.fps);
      split.push_back(static_cast<int64_t>(corpus.info[i].split));
      const ClipInfo& info = corpus.info[i];
      clips.push_back({{"name", info.name},
                       {"dataset", info.dataset},
                       {"subject", info.subject},
                       {"rig", info.rig},
                       {"take", info.take},
                       {"description", info.description},
                       {"source_path", info.source_path}});
    }
    nlohmann::json meta = {{"body_model", corpus.body_model},
                           {"body_model_fingerprint", corpus.body_model_fingerprint},
                           {"fps", corpus.fps},
                           {"clips", clips}};
    std::map<std::string, io::NpyArray> arrays;
    arrays["format"] = io::NpyArray::FromString("motionprior-corpus");
    const int64_t version = kCorpusVersion;
    arrays["version"] = io::NpyArray::FromInt64({1}, &version);
    arrays["meta"] = io::NpyArray::FromString(meta.dump(-1, ' ', true, nlohmann::json::error_handler_t::replace));
    const at::Tensor all_rotations = at::cat(rotations);
    arrays["rotations"] = io::TensorToNpy(options.quantize_rotations ? QuantizeRotations(all_rotations) : all_rotations);
    arrays["translation"] = io::TensorToNpy(at::cat(translation));
    arrays["timestamps"] = io::TensorToNpy(at::cat(timestamps));
    arrays["betas"] = io::TensorToNpy(at::stack(betas));
    arrays["clip_start"] = io::NpyArray::FromInt64({static_cast<int64_t>(start.size())}, start.data());
    arrays["fps"] = io::NpyArray::FromFloat64({static_cast<int64_t>(fps.size())}, fps.data());
    arrays["split"] = io::NpyArray::FromInt64({static_cast<int64_t>(split.size())}, split.data());
    return io::WriteNpz(path, arrays, /*compress=*/true);
  });
}

absl::StatusOr<Corpus> LoadCorpus(const std::string& path) {
  MP_ASSIGN_OR_RETURN(io::NpzArchive archive, io::ReadNpz(path));
  MP_ASSIGN_OR_RETURN(const io::NpyArray* format, archive.Get("format"));
  if (format->StringAt(0) != "motionprior-corpus") {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": not a motionprior corpus (format '", format->StringAt(0), "')"));
  }
  MP_ASSIGN_OR_RETURN(const io::NpyArray* version_array, archive.Get("version"));
  MP_ASSIGN_OR_RETURN(at::Tensor version, io::NpyToTensor(*version_array, path + ":version"));
  if (version.numel() != 1 || version.item<int64_t>() != kCorpusVersion) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": corpus version ",
                                                   version.numel() ? version.item<int64_t>() : -1,
                                                   ", this program reads version ", kCorpusVersion));
  }
  return CatchTorchErrors("LoadCorpus", [&]() -> absl::StatusOr<Corpus> {
    auto tensor = [&](const char* key) -> absl::StatusOr<at::Tensor> {
      MP_ASSIGN_OR_RETURN(const io::NpyArray* a, archive.Get(key));
      return io::NpyToTensor(*a, absl::StrCat(path, ":", key));
    };
    MP_ASSIGN_OR_RETURN(at::Tensor rotations, tensor("rotations"));
    MP_ASSIGN_OR_RETURN(at::Tensor translation, tensor("translation"));
    MP_ASSIGN_OR_RETURN(at::Tensor timestamps, tensor("timestamps"));
    MP_ASSIGN_OR_RETURN(at::Tensor betas, tensor("betas"));
    MP_ASSIGN_OR_RETURN(at::Tensor start, tensor("clip_start"));
    MP_ASSIGN_OR_RETURN(at::Tensor fps, tensor("fps"));
    MP_ASSIGN_OR_RETURN(at::Tensor split, tensor("split"));
    MP_ASSIGN_OR_RETURN(const io::NpyArray* meta_array, archive.Get("meta"));
    const nlohmann::json meta = nlohmann::json::parse(meta_array->StringAt(0), nullptr, false);
    const int64_t clips = start.numel() - 1;
    if (meta.is_discarded() || !meta.contains("clips") || static_cast<int64_t>(meta["clips"].size()) != clips ||
        betas.dim() != 2 || betas.size(0) != clips || fps.numel() != clips || split.numel() != clips ||
        rotations.dim() != 3 || rotations.size(1) != body::kNumModelledJoints || rotations.size(2) != 6 ||
        translation.size(0) != rotations.size(0) || timestamps.size(0) != rotations.size(0)) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": arrays of the corpus do not agree in size"));
    }
    Corpus corpus;
    corpus.body_model = meta.value("body_model", "");
    corpus.body_model_fingerprint = meta.value("body_model_fingerprint", "");
    corpus.fps = meta.value("fps", 0.0);
    rotations = rotations.scalar_type() == at::kShort ? DequantizeRotations(rotations) : rotations.to(at::kFloat);
    translation = translation.to(at::kFloat);
    timestamps = timestamps.to(at::kFloat);
    betas = betas.to(at::kFloat);
    const int64_t* s = start.data_ptr<int64_t>();
    for (int64_t c = 0; c < clips; ++c) {
      if (s[c + 1] <= s[c] || s[c + 1] > rotations.size(0)) {
        return absl::InvalidArgumentError(absl::StrCat(path, ": clip_start is not increasing at clip ", c));
      }
      const nlohmann::json& j = meta["clips"][c];
      BodyMotion m;
      m.rotations = rotations.narrow(0, s[c], s[c + 1] - s[c]);
      m.translation = translation.narrow(0, s[c], s[c + 1] - s[c]);
      m.timestamps = timestamps.narrow(0, s[c], s[c + 1] - s[c]);
      m.betas = betas[c];
      m.fps = fps[c].item<double>();
      m.name = j.value("name", "");
      ClipInfo info;
      info.name = m.name;
      info.dataset = j.value("dataset", "");
      info.subject = j.value("subject", "");
      info.rig = j.value("rig", "");
      info.take = j.value("take", "");
      info.description = j.value("description", "");
      info.source_path = j.value("source_path", "");
      const int64_t split_value = split[c].item<int64_t>();
      if (split_value < 0 || split_value > 2) {
        return absl::InvalidArgumentError(absl::StrCat(path, ": clip ", c, " has split ", split_value));
      }
      info.split = static_cast<Split>(split_value);
      corpus.clips.push_back(std::move(m));
      corpus.info.push_back(std::move(info));
    }
    return corpus;
  });
}

}  // namespace motionprior::motion
