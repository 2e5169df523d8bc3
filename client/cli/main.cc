// motionprior: the command-line client of motionprior-server (no libtorch).
//
//   motionprior info                                   # model version, m, D, joints, limits
//   motionprior health                                 # SERVING / NOT_SERVING
//   motionprior encode walk.npz -o walk_latents.npz    # motion (.npz/.json/.csv) -> latents
//   motionprior encode 02_07.bvh.gz --rig cmu_iclone_cc -o l.npz   # via motionprior-encode-file
//   motionprior decode walk_latents.npz --fps 30 -o walk.bvh
//   motionprior decode walk_latents.npz --timestamps 0,0.1,0.37 --joints -o poses.csv
//   motionprior sample --count 2 --duration_s 4 --seed 7 -o sample.bvh
//
// Common flags: --target host:port (default $MOTIONPRIOR_TARGET or
// 127.0.0.1:50051), --timeout_s, --json (print the result as JSON on stdout).
// File formats: client/cli/motion_files.h. BVH / AMC / AMASS input and corpus
// clips are handed to motionprior-encode-file (a tool that links core's
// importers), found beside this program or on PATH.
//
// Exit codes: 0 success (health: SERVING); 1 other error; 2 bad usage or
// invalid input (INVALID_ARGUMENT); 3 file not found; 4 server unreachable or
// too slow (UNAVAILABLE, DEADLINE_EXCEEDED); 5 over a server limit
// (RESOURCE_EXHAUSTED); 6 health: not serving.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <cstdlib>
#include <iostream>

#include "absl/strings/str_cat.h"
#include "client/cli/motion_files.h"
#include "client/motionprior_client.h"

namespace {

namespace cl = ::motionprior::client;
namespace cli = ::motionprior::cli;

constexpr int kExitOk = 0, kExitError = 1, kExitInvalid = 2, kExitNotFound = 3, kExitUnavailable = 4,
              kExitLimit = 5, kExitNotServing = 6;

int ExitCode(const absl::Status& s) {
  switch (s.code()) {
    case absl::StatusCode::kOk:
      return kExitOk;
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kFailedPrecondition:
    case absl::StatusCode::kOutOfRange:
      return kExitInvalid;
    case absl::StatusCode::kNotFound:
      return kExitNotFound;
    case absl::StatusCode::kUnavailable:
    case absl::StatusCode::kDeadlineExceeded:
      return kExitUnavailable;
    case absl::StatusCode::kResourceExhausted:
      return kExitLimit;
    default:
      return kExitError;
  }
}

int Fail(const absl::Status& s) {
  std::fprintf(stderr, "motionprior: %s: %s\n", absl::StatusCodeToString(s.code()).c_str(),
               std::string(s.message()).c_str());
  return ExitCode(s);
}

struct Common {
  std::string target;
  double timeout_s = 30.0;
  bool json = false;
};

absl::StatusOr<std::unique_ptr<cl::MotionPriorClient>> Connect(const Common& common) {
  cl::ClientOptions options;
  options.target = common.target;
  options.timeout_s = common.timeout_s;
  return cl::MotionPriorClient::Connect(options);
}

void PrintJson(const nlohmann::json& j) { std::cout << j.dump(1) << "\n"; }

int RunInfo(const Common& common) {
  auto client = Connect(common);
  if (!client.ok()) return Fail(client.status());
  absl::StatusOr<cl::ModelInfo> info = (*client)->GetModelInfo();
  if (!info.ok()) return Fail(info.status());
  if (common.json) {
    PrintJson(cli::ModelInfoToJson(*info));
    return kExitOk;
  }
  std::printf("model %s (%s)\n  m = %lld primitives, D = %lld, S = %lld betas, trained %lld steps",
              info->model_version.c_str(), info->server_version.c_str(), (long long)info->num_primitives,
              (long long)info->latent_dim, (long long)info->num_betas, (long long)info->training_step);
  if (info->validation_mpjpe_mm > 0) std::printf(", validation MPJPE %.1f mm", info->validation_mpjpe_mm);
  std::printf("\n  body model %s: %lld vertices, %lld joints, %lld betas\n", info->body_model.name.c_str(),
              (long long)info->body_model.num_vertices, (long long)info->body_model.num_joints,
              (long long)info->body_model.num_betas);
  std::printf("  pose joints (%zu):", info->pose_joint_names.size());
  for (const std::string& j : info->pose_joint_names) std::printf(" %s", j.c_str());
  const cl::Limits& l = info->limits;
  std::printf("\n  limits: %lld frames, %lld timestamps, %lld vertices, %lld bytes, %lld samples, %.0f s\n",
              (long long)l.max_frames, (long long)l.max_timestamps, (long long)l.max_vertices,
              (long long)l.max_message_bytes, (long long)l.max_sample_count, l.max_duration_s);
  return kExitOk;
}

int RunHealth(const Common& common, const std::string& service) {
  auto client = Connect(common);
  if (!client.ok()) return Fail(client.status());
  absl::StatusOr<cl::HealthStatus> status = (*client)->Health(service);
  if (!status.ok()) return Fail(status.status());
  if (common.json) {
    PrintJson({{"service", service}, {"status", cl::HealthStatusName(*status)}});
  } else {
    std::printf("%s\n", cl::HealthStatusName(*status));
  }
  return *status == cl::HealthStatus::kServing ? kExitOk : kExitNotServing;
}

struct EncodeArgs {
  std::string input, output, rig, corpus, clip;
  double fps = 0;
};

// BVH / AMC / AMASS files and corpus clips need core's importers (libtorch),
// which this light program does not link: they go to motionprior-encode-file,
// looked up beside this program (build tree: ../tools/), then on $PATH.
bool NeedsImporter(const EncodeArgs& a) {
  const std::string ext = cli::Extension(a.input);
  if (!a.corpus.empty() || ext == "bvh" || ext == "amc" || ext == "gz") return true;
  if (ext != "npz") return false;
  absl::StatusOr<cl::PoseSequence> probe = cli::ReadMotionFile(a.input);
  return !probe.ok() && absl::IsNotFound(probe.status()) &&
         probe.status().message().find("rotations") != absl::string_view::npos;  // AMASS: "poses", no "rotations".
}

int DelegateToImporter(const Common& common, const EncodeArgs& a) {
  std::error_code error;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", error);
  std::string tool = "motionprior-encode-file";
  for (const std::filesystem::path& candidate : {self.parent_path() / tool, self.parent_path() / ".." / "tools" / tool}) {
    if (!error && std::filesystem::exists(candidate)) tool = candidate.string();
  }
  std::vector<std::string> args = {tool, "--target", common.target, "--timeout_s", std::to_string(common.timeout_s)};
  if (!a.input.empty()) args.push_back(a.input);
  if (!a.output.empty()) args.insert(args.end(), {"-o", a.output});
  if (!a.rig.empty()) args.insert(args.end(), {"--rig", a.rig});
  if (a.fps > 0) args.insert(args.end(), {"--fps", std::to_string(a.fps)});
  if (!a.corpus.empty()) args.insert(args.end(), {"--corpus", a.corpus, "--clip", a.clip});
  std::vector<char*> argv;
  for (std::string& s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  execvp(argv[0], argv.data());
  return Fail(absl::NotFoundError(absl::StrCat(a.input, ": importing BVH / AMC / AMASS / corpus clips needs ",
                                               "motionprior-encode-file, which was not found beside this program "
                                               "or on PATH")));
}

int RunEncode(const Common& common, const EncodeArgs& a) {
  if (NeedsImporter(a)) {
    if (a.output.empty()) return Fail(absl::InvalidArgumentError("-o: give the latents file to write"));
    return DelegateToImporter(common, a);
  }
  if (a.input.empty()) return Fail(absl::InvalidArgumentError("give a motion file (or --corpus with --clip)"));
  const std::string& input = a.input;
  const std::string& output = a.output;
  absl::StatusOr<cl::PoseSequence> motion = cli::ReadMotionFile(input);
  if (!motion.ok()) return Fail(motion.status());
  auto client = Connect(common);
  if (!client.ok()) return Fail(client.status());
  absl::StatusOr<cl::Latents> latents = (*client)->Encode(*motion);
  if (!latents.ok()) return Fail(latents.status());
  if (!output.empty()) {
    if (absl::Status s = cli::WriteLatentsFile(output, *latents); !s.ok()) return Fail(s);
  }
  if (common.json) {
    PrintJson(cli::LatentsToJson(*latents));
  } else {
    std::printf("encoded %zu frames (%.3f s) into %lld x %lld latents (model %s)%s%s\n", motion->timestamps_s.size(),
                latents->duration_s, (long long)latents->z.shape.at(0), (long long)latents->z.shape.at(1),
                latents->model_version.c_str(), output.empty() ? "" : " -> ", output.c_str());
  }
  return kExitOk;
}

cl::DecodeOutputs OutputsFor(const std::string& output, bool joints, bool vertices, cl::RotationFormat format) {
  cl::DecodeOutputs o;
  o.rotation_format = format;
  o.joints = joints;
  o.vertices = vertices;
  o.bvh = cli::Extension(output) == "bvh";
  return o;
}

int WriteDecoded(const Common& common, const std::string& output, const cl::DecodedMotion& decoded) {
  if (!output.empty()) {
    if (absl::Status s = cli::WriteDecodedFile(output, decoded); !s.ok()) return Fail(s);
  }
  if (common.json) {
    PrintJson(cli::DecodedToJson(decoded));
  } else {
    std::printf("decoded %zu frames%s%s\n", decoded.motion.timestamps_s.size(), output.empty() ? "" : " -> ",
                output.c_str());
  }
  return kExitOk;
}

struct DecodeArgs {
  std::string latents, output, timestamps, timestamps_file, rotation_format = "6d";
  double fps = 0;
  bool joints = false, vertices = false;
};

int RunDecode(const Common& common, const DecodeArgs& a) {
  absl::StatusOr<cl::RotationFormat> format = cl::ParseRotationFormat(a.rotation_format);
  if (!format.ok()) return Fail(format.status());
  absl::StatusOr<cl::Latents> latents = cli::ReadLatentsFile(a.latents);
  if (!latents.ok()) return Fail(latents.status());
  const int sources = (a.fps > 0) + !a.timestamps.empty() + !a.timestamps_file.empty();
  if (sources != 1) return Fail(absl::InvalidArgumentError("give exactly one of --fps, --timestamps, --timestamps_file"));
  auto client = Connect(common);
  if (!client.ok()) return Fail(client.status());
  const cl::DecodeOutputs outputs = OutputsFor(a.output, a.joints, a.vertices, *format);
  absl::StatusOr<cl::DecodedMotion> decoded;
  if (a.fps > 0) {
    decoded = (*client)->DecodeAtFps(*latents, a.fps, outputs);
  } else {
    absl::StatusOr<std::string> text = a.timestamps_file.empty() ? absl::StatusOr<std::string>(a.timestamps)
                                                                 : cli::ReadTextFile(a.timestamps_file);
    if (!text.ok()) return Fail(text.status());
    absl::StatusOr<std::vector<double>> t =
        cli::ParseTimestamps(*text, a.timestamps_file.empty() ? "--timestamps" : a.timestamps_file);
    if (!t.ok()) return Fail(t.status());
    decoded = (*client)->Decode(*latents, *t, outputs);
  }
  if (!decoded.ok()) return Fail(decoded.status());
  return WriteDecoded(common, a.output, *decoded);
}

struct SampleArgs {
  int count = 1;
  double duration_s = 4.0, fps = 30.0;
  uint64_t seed = 0;
  double temperature = 1.0;
  std::string output;
};

// "out.bvh" -> "out_1.bvh" for the second of several samples.
std::string NumberedPath(const std::string& path, int index, int count) {
  if (count == 1) return path;
  const size_t dot = path.rfind('.');
  return dot == std::string::npos ? absl::StrCat(path, "_", index)
                                  : absl::StrCat(path.substr(0, dot), "_", index, path.substr(dot));
}

int RunSample(const Common& common, const SampleArgs& a) {
  const std::string ext = cli::Extension(a.output);
  const bool latents_only = ext == "npz" && a.fps <= 0;
  cl::SampleRequest request;
  request.count = a.count;
  request.duration_s = a.duration_s;
  request.seed = a.seed;
  request.temperature = a.temperature;
  if (!latents_only) request.decode_fps = a.fps;
  request.decode_outputs.bvh = ext == "bvh";
  auto client = Connect(common);
  if (!client.ok()) return Fail(client.status());
  absl::StatusOr<cl::SampleResult> result = (*client)->Sample(request);
  if (!result.ok()) return Fail(result.status());
  nlohmann::json json = nlohmann::json::array();
  for (int i = 0; i < static_cast<int>(result->latents.size()); ++i) {
    const std::string path = a.output.empty() ? "" : NumberedPath(a.output, i, a.count);
    absl::Status s = absl::OkStatus();
    if (!path.empty()) {
      s = latents_only || i >= static_cast<int>(result->decoded.size())
              ? cli::WriteLatentsFile(path, result->latents[i])
              : cli::WriteDecodedFile(path, result->decoded[i]);
    }
    if (!s.ok()) return Fail(s);
    nlohmann::json item = {{"latents", cli::LatentsToJson(result->latents[i])}};
    if (i < static_cast<int>(result->decoded.size())) item["decoded"] = cli::DecodedToJson(result->decoded[i]);
    json.push_back(item);
    if (!common.json) std::printf("sample %d (seed %llu)%s%s\n", i, (unsigned long long)a.seed, path.empty() ? "" : " -> ", path.c_str());
  }
  if (common.json) PrintJson(json);
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("motionprior: client of the motion-prior gRPC service");
  app.require_subcommand(1);
  Common common;
  const char* env_target = std::getenv("MOTIONPRIOR_TARGET");
  common.target = env_target != nullptr ? env_target : "127.0.0.1:50051";
  app.add_option("--target", common.target, "server host:port (default $MOTIONPRIOR_TARGET or 127.0.0.1:50051)");
  app.add_option("--timeout_s", common.timeout_s, "deadline of each call, seconds (retries included)");
  app.add_flag("--json", common.json, "print the result as JSON on stdout");

  CLI::App* info = app.add_subcommand("info", "model version, m, D, joints, body model, limits");
  std::string service;
  CLI::App* health = app.add_subcommand("health", "grpc.health.v1 status (exit 0 when SERVING, 6 otherwise)");
  health->add_option("--service", service, "\"\" (the server) or motionprior.v1.MotionPrior");
  EncodeArgs encode_args;
  CLI::App* encode = app.add_subcommand(
      "encode", "motion (.npz, .json, .csv; BVH / AMC / AMASS / corpus clip via motionprior-encode-file) -> latents");
  encode->add_option("input", encode_args.input, "motion file");
  encode->add_option("-o,--output", encode_args.output, "latents file (.npz or .json)");
  encode->add_option("--rig", encode_args.rig, "BVH / AMC: joint map name (e.g. cmu_mb, cmu_daz, hdm05)");
  encode->add_option("--fps", encode_args.fps, "BVH / AMC: true frame rate, overriding the file's");
  encode->add_option("--corpus", encode_args.corpus, "corpus file instead of an input (with --clip)");
  encode->add_option("--clip", encode_args.clip, "with --corpus: the clip's name, e.g. cmu_daz/60_01");
  DecodeArgs decode_args;
  CLI::App* decode = app.add_subcommand("decode", "latents + timestamps or --fps -> .bvh, .csv, .npz or .json");
  decode->add_option("latents", decode_args.latents, "latents file (.npz or .json)")->required();
  decode->add_option("-o,--output", decode_args.output, "output (.bvh, .csv, .npz, .json)");
  decode->add_option("--fps", decode_args.fps, "decode at this rate over the whole clip");
  decode->add_option("--timestamps", decode_args.timestamps, "comma-separated seconds, e.g. 0,0.1,0.37");
  decode->add_option("--timestamps_file", decode_args.timestamps_file, "file of seconds (one per line or commas)");
  decode->add_option("--rotation_format", decode_args.rotation_format, "6d, axis_angle or matrix");
  decode->add_flag("--joints", decode_args.joints, "also the 22 joint positions");
  decode->add_flag("--vertices", decode_args.vertices, "also the mesh vertices (.npz / .json)");
  SampleArgs sample_args;
  CLI::App* sample = app.add_subcommand("sample", "draw motions from the prior -> .bvh (or latents .npz / .json)");
  sample->add_option("--count", sample_args.count, "motions");
  sample->add_option("--duration_s", sample_args.duration_s, "seconds per motion");
  sample->add_option("--seed", sample_args.seed, "random seed (same seed, same motions)");
  sample->add_option("--temperature", sample_args.temperature, "scales the prior's standard deviation");
  sample->add_option("--fps", sample_args.fps, "decode rate (0 with .npz output: latents only)");
  sample->add_option("-o,--output", sample_args.output, "output; several samples get _0, _1, ... suffixes");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitInvalid;
  }
  if (*info) return RunInfo(common);
  if (*health) return RunHealth(common, service);
  if (*encode) return RunEncode(common, encode_args);
  if (*decode) return RunDecode(common, decode_args);
  if (*sample) return RunSample(common, sample_args);
  return kExitInvalid;
}
