#include "core/motion/bvh_import.h"

#include <cmath>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/io/gzip_file.h"
#include "core/motion/text_input.h"
#include "core/util/status_macros.h"

namespace motionprior::motion {
namespace {

constexpr double kDegrees = M_PI / 180.0;

// One channel: which joint, position or rotation, which axis.
struct Channel {
  int64_t joint = 0;
  bool rotation = false;
  int axis = 0;  // 0 X, 1 Y, 2 Z.
};

constexpr int kMaxJointDepth = 256;

class BvhParser {
 public:
  BvhParser(absl::string_view text, absl::string_view source) : cursor_(text), source_(source) {}

  absl::StatusOr<SkeletonMotion> Parse() {
    motion_.source = std::string(source_);
    MP_RETURN_IF_ERROR(ExpectKeyword("HIERARCHY"));
    MP_RETURN_IF_ERROR(NextTokens());
    if (tokens_.empty() || tokens_[0] != "ROOT") return Error("expected 'ROOT <name>'");
    MP_RETURN_IF_ERROR(ParseJoint(-1, 0));
    MP_RETURN_IF_ERROR(NextTokens());
    if (tokens_.size() > 0 && tokens_[0] == "ROOT") {
      return Error("a second ROOT: files with several skeletons are not supported");
    }
    if (tokens_.empty() || tokens_[0] != "MOTION") return Error("expected 'MOTION' after the hierarchy");
    MP_RETURN_IF_ERROR(ParseMotion());
    return std::move(motion_);
  }

 private:
  absl::Status Error(absl::string_view what) const {
    return absl::InvalidArgumentError(absl::StrCat(source_, ":", cursor_.line_number(), ": ", what));
  }

  // Reads the next non-empty line's tokens; an error at the end of the text.
  absl::Status NextTokens() {
    while (cursor_.Next()) {
      tokens_ = cursor_.Tokens();
      if (!tokens_.empty()) return absl::OkStatus();
    }
    return absl::InvalidArgumentError(absl::StrCat(source_, ":", cursor_.line_number(),
                                                   ": unexpected end of file (truncated?)"));
  }

  absl::Status ExpectKeyword(absl::string_view keyword) {
    MP_RETURN_IF_ERROR(NextTokens());
    if (tokens_[0] != keyword) return Error(absl::StrCat("expected '", keyword, "', found '", tokens_[0], "'"));
    return absl::OkStatus();
  }

  absl::Status ExpectOpenBrace() {
    MP_RETURN_IF_ERROR(NextTokens());
    if (tokens_[0] != "{") return Error(absl::StrCat("expected '{', found '", tokens_[0], "'"));
    if (tokens_.size() > 1) return Error("unexpected text after '{'");
    return absl::OkStatus();
  }

  absl::Status ParseOffset(Eigen::Vector3d* offset) {
    if (tokens_.size() != 4) return Error(absl::StrCat("OFFSET needs 3 numbers, found ", tokens_.size() - 1));
    for (int i = 0; i < 3; ++i) {
      if (!ParseFiniteDouble(tokens_[i + 1], &(*offset)[i])) {
        return Error(absl::StrCat("OFFSET value '", tokens_[i + 1], "' is not a finite number"));
      }
    }
    return absl::OkStatus();
  }

  absl::Status ParseChannels(int64_t joint) {
    if (tokens_.size() < 2) return Error("CHANNELS needs a count");
    double count = 0;
    if (!ParseFiniteDouble(tokens_[1], &count) || count < 0 || count != std::floor(count)) {
      return Error(absl::StrCat("CHANNELS count '", tokens_[1], "' is not a non-negative integer"));
    }
    // Compared as doubles: a count beyond size_t's range must not be converted (bvh_fuzzer, UBSan).
    if (count != static_cast<double>(tokens_.size() - 2)) {
      return Error(absl::StrCat("CHANNELS says ", count, " channels but names ", tokens_.size() - 2));
    }
    for (size_t i = 2; i < tokens_.size(); ++i) {
      const std::string name = absl::AsciiStrToLower(tokens_[i]);
      Channel c;
      c.joint = joint;
      if (name.size() != 9 || (name.substr(1) != "position" && name.substr(1) != "rotation") ||
          (name[0] != 'x' && name[0] != 'y' && name[0] != 'z')) {
        return Error(absl::StrCat("unknown channel '", tokens_[i], "' (expected X/Y/Z position or rotation)"));
      }
      c.axis = name[0] - 'x';
      c.rotation = name.substr(1) == "rotation";
      if (!c.rotation && joint != 0) has_joint_translations_ = true;
      channels_.push_back(c);
    }
    return absl::OkStatus();
  }

  // Current tokens are "ROOT name" or "JOINT name", `depth` joints below the
  // root. Joints recurse: the depth is bounded so that a hostile file cannot
  // exhaust the stack (real rigs nest 10-30 deep).
  absl::Status ParseJoint(int64_t parent, int depth) {
    if (tokens_.size() < 2) return Error(absl::StrCat("'", tokens_[0], "' needs a joint name"));
    if (depth > kMaxJointDepth) {
      return Error(absl::StrCat("joints nest deeper than ", kMaxJointDepth, " levels"));
    }
    const int64_t joint = motion_.num_joints();
    // Names with spaces are rare but legal in some exporters: keep them whole.
    std::vector<absl::string_view> name_parts(tokens_.begin() + 1, tokens_.end());
    motion_.names.push_back(absl::StrJoin(name_parts, " "));
    motion_.parents.push_back(parent);
    motion_.offsets.push_back(Eigen::Vector3d::Zero());
    MP_RETURN_IF_ERROR(ExpectOpenBrace());
    bool seen_offset = false;
    while (true) {
      MP_RETURN_IF_ERROR(NextTokens());
      const absl::string_view key = tokens_[0];
      if (key == "OFFSET") {
        MP_RETURN_IF_ERROR(ParseOffset(&motion_.offsets[joint]));
        seen_offset = true;
      } else if (key == "CHANNELS") {
        MP_RETURN_IF_ERROR(ParseChannels(joint));
      } else if (key == "JOINT") {
        MP_RETURN_IF_ERROR(ParseJoint(joint, depth + 1));
      } else if (key == "End") {
        MP_RETURN_IF_ERROR(ParseEndSite(joint));
      } else if (key == "}") {
        break;
      } else {
        return Error(absl::StrCat("unexpected '", key, "' in joint '", motion_.names[joint], "'"));
      }
    }
    if (!seen_offset) return Error(absl::StrCat("joint '", motion_.names[joint], "' has no OFFSET"));
    return absl::OkStatus();
  }

  absl::Status ParseEndSite(int64_t parent) {
    motion_.names.push_back(absl::StrCat(motion_.names[parent], "_end"));
    motion_.parents.push_back(parent);
    motion_.offsets.push_back(Eigen::Vector3d::Zero());
    const int64_t joint = motion_.num_joints() - 1;
    MP_RETURN_IF_ERROR(ExpectOpenBrace());
    while (true) {
      MP_RETURN_IF_ERROR(NextTokens());
      if (tokens_[0] == "OFFSET") {
        MP_RETURN_IF_ERROR(ParseOffset(&motion_.offsets[joint]));
      } else if (tokens_[0] == "}") {
        return absl::OkStatus();
      } else {
        return Error(absl::StrCat("unexpected '", tokens_[0], "' in an End Site"));
      }
    }
  }

  absl::Status ParseMotion() {
    MP_RETURN_IF_ERROR(NextTokens());
    if (tokens_[0] != "Frames:" || tokens_.size() != 2) return Error("expected 'Frames: <count>'");
    double frames = 0;
    if (!ParseFiniteDouble(tokens_[1], &frames) || frames < 1 || frames != std::floor(frames)) {
      return Error(absl::StrCat("frame count '", tokens_[1], "' is not a positive integer"));
    }
    MP_RETURN_IF_ERROR(NextTokens());
    if (tokens_.size() != 3 || tokens_[0] != "Frame" || tokens_[1] != "Time:") {
      return Error("expected 'Frame Time: <seconds>'");
    }
    double frame_time = 0;
    if (!ParseFiniteDouble(tokens_[2], &frame_time) || frame_time <= 0) {
      return Error(absl::StrCat("frame time '", tokens_[2], "' is not a positive number"));
    }
    motion_.fps = 1.0 / frame_time;
    const int64_t joints = motion_.num_joints();
    const int64_t num_frames = static_cast<int64_t>(frames);
    motion_.num_frames = num_frames;
    motion_.local_rotations.assign(num_frames * joints, Eigen::Matrix3d::Identity());
    motion_.root_positions.assign(num_frames, motion_.offsets[0]);
    if (has_joint_translations_) motion_.joint_translations.assign(num_frames * joints, Eigen::Vector3d::Zero());
    std::vector<double> values(channels_.size());
    for (int64_t f = 0; f < num_frames; ++f) {
      if (!cursor_.Next()) {
        return Error(absl::StrCat("the header promises ", num_frames, " frames but the file ends after ", f,
                                  " (truncated?)"));
      }
      const std::vector<absl::string_view> tokens = cursor_.Tokens();
      if (tokens.size() != channels_.size()) {
        return Error(absl::StrCat("frame ", f, " has ", tokens.size(), " values, expected ", channels_.size(),
                                  " (one per channel)"));
      }
      for (size_t c = 0; c < tokens.size(); ++c) {
        if (!ParseFiniteDouble(tokens[c], &values[c])) {
          return Error(absl::StrCat("frame ", f, ", value ", c + 1, " ('", tokens[c], "', channel of joint '",
                                    motion_.names[channels_[c].joint], "') is not a finite number"));
        }
      }
      ApplyFrame(f, values);
    }
    while (cursor_.Next()) {
      if (!cursor_.Tokens().empty()) return Error("text after the last frame");
    }
    return absl::OkStatus();
  }

  void ApplyFrame(int64_t f, const std::vector<double>& values) {
    const int64_t joints = motion_.num_joints();
    Eigen::Matrix3d* rotations = &motion_.local_rotations[f * joints];
    for (size_t c = 0; c < channels_.size(); ++c) {
      const Channel& ch = channels_[c];
      if (ch.rotation) {
        const Eigen::Vector3d axis = Eigen::Vector3d::Unit(ch.axis);
        rotations[ch.joint] = rotations[ch.joint] * Eigen::AngleAxisd(values[c] * kDegrees, axis).toRotationMatrix();
      } else if (ch.joint == 0) {
        motion_.root_positions[f][ch.axis] = motion_.offsets[0][ch.axis] + values[c];
      } else {
        motion_.joint_translations[f * joints + ch.joint][ch.axis] = values[c];
      }
    }
  }

  LineCursor cursor_;
  absl::string_view source_;
  std::vector<absl::string_view> tokens_;
  std::vector<Channel> channels_;
  bool has_joint_translations_ = false;
  SkeletonMotion motion_;
};

}  // namespace

absl::StatusOr<SkeletonMotion> ParseBvh(absl::string_view text, absl::string_view source) {
  BvhParser parser(text, source);
  MP_ASSIGN_OR_RETURN(SkeletonMotion motion, parser.Parse());
  MP_RETURN_IF_ERROR(ValidateSkeletonMotion(motion));
  return motion;
}

absl::StatusOr<SkeletonMotion> ReadBvh(const std::string& path) {
  MP_ASSIGN_OR_RETURN(std::string text, io::ReadMaybeGzippedFile(path));
  return ParseBvh(text, path);
}

}  // namespace motionprior::motion
