// motionprior-encode-file: encodes a capture file or a corpus clip through a
// running motionprior-server. Unlike the light `motionprior` CLI it links
// core (the BVH / ASF-AMC / AMASS importers and retargeting need libtorch);
// the network call goes through the client library.
//
//   motionprior-encode-file walk.bvh --rig cmu_mb -o walk_latents.npz
//   motionprior-encode-file 02_01.amc --rig cmu_asf -o latents.json
//   motionprior-encode-file amass/run.npz -o latents.npz             # AMASS .npz: no rig needed
//   motionprior-encode-file --corpus build/corpus_v2.npz --clip cmu_daz/60_01 -o latents.npz
//
// Exit codes as `motionprior` (0 ok, 1 error, 2 invalid input, 3 not found,
// 4 server unavailable, 5 over a server limit).
#include <CLI/CLI.hpp>
#include <cstdio>

#include "client/cli/motion_files.h"
#include "client/cli/tls_flags.h"
#include "client/motionprior_client.h"
#include "core/body/body_model.h"
#include "core/motion/body_motion_io.h"
#include "core/motion/clip_importer.h"
#include "core/motion/corpus.h"
#include "core/util/status_macros.h"
#include "tools/support/client_motion.h"
#include "tools/support/corpus_inputs.h"
#include "tools/support/program.h"

namespace {

namespace cl = ::motionprior::client;
namespace mm = ::motionprior::motion;

namespace program = motionprior::program;
constexpr char kProgram[] = "motionprior-encode-file";

absl::StatusOr<mm::BodyMotion> FromCorpus(const std::string& corpus_path, const std::string& clip) {
  absl::StatusOr<mm::Corpus> corpus = mm::LoadCorpus(corpus_path);
  if (!corpus.ok()) return corpus.status();
  absl::StatusOr<mm::BodyMotion> motion = corpus->Clip(clip);
  if (!motion.ok()) return absl::NotFoundError(corpus_path + ": " + std::string(motion.status().message()));
  return motion;
}

absl::StatusOr<mm::BodyMotion> FromFile(const mm::ClipRequest& request, const std::string& model_path,
                                        const std::string& joint_maps) {
  MP_ASSIGN_OR_RETURN(std::unique_ptr<motionprior::tools::ImportInputs> inputs,
                      motionprior::tools::LoadImportInputs(model_path, joint_maps));
  return inputs->Importer().Import(request);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("motionprior-encode-file: BVH / ASF-AMC / AMASS file or corpus clip -> latents, via the server");
  mm::ClipRequest request;
  std::string format, model_path = "models/open_body.npz", joint_maps = mm::DefaultJointMapDir();
  std::string corpus, clip, output, motion_out;
  cl::ClientOptions options;
  app.add_option("input", request.path, "motion file (.bvh[.gz], .amc[.gz], AMASS .npz)");
  app.add_option("--rig", request.rig, "joint map name for BVH / AMC (e.g. cmu_mb, cmu_daz, hdm05)");
  app.add_option("--format", format, "bvh, amc or amass (default: from the file name)");
  app.add_option("--fps", request.fps, "true frame rate, overriding the file's");
  app.add_option("--model", model_path, "body model to retarget onto (the server's)");
  app.add_option("--joint-maps", joint_maps, "folder of <rig>.json joint maps");
  app.add_option("--corpus", corpus, "corpus file (motionprior-build-corpus) instead of an input file");
  app.add_option("--clip", clip, "with --corpus: the clip's name, e.g. cmu_daz/60_01");
  app.add_option("-o,--output", output, "latents file (.npz or .json)")->required();
  app.add_option("--motion-out", motion_out, "also write the imported motion (BodyMotion .npz)");
  app.add_option("--target", options.target, "server host:port");
  cl::AddTlsFlags(app, &options.tls);
  cl::AddTokenFlag(app, &options.bearer_token);
  app.add_option("--timeout-s", options.timeout_s, "deadline of the Encode call, seconds");
  int64_t refine = -1;
  double refine_ms = 0;
  app.add_option("--refine", refine, "refinement steps through the decoder (default: the server's)");
  app.add_option("--refine-ms", refine_ms, "refinement time budget, milliseconds (0: none)");
  if (std::optional<int> exit = motionprior::program::ParseCommandLine(app, argc, argv)) return *exit;
  if (request.path.empty() == corpus.empty()) {
    return program::Fail(kProgram, absl::InvalidArgumentError("give an input file or --corpus with --clip"));
  }
  absl::StatusOr<mm::BodyMotion> motion;
  if (!corpus.empty()) {
    motion = FromCorpus(corpus, clip);
  } else {
    absl::StatusOr<mm::MotionFormat> parsed = mm::ParseMotionFormat(format);
    if (!parsed.ok()) return program::Fail(kProgram, parsed.status());
    request.format = *parsed;
    motion = FromFile(request, model_path, joint_maps);
  }
  if (!motion.ok()) return program::Fail(kProgram, motion.status());
  if (!motion_out.empty()) {
    if (absl::Status s = mm::WriteBodyMotionNpz(motion_out, *motion); !s.ok()) return program::Fail(kProgram, s);
  }
  auto client = cl::MotionPriorClient::Connect(options);
  if (!client.ok()) return program::Fail(kProgram, client.status());
  absl::StatusOr<cl::Latents> latents = absl::UnknownError("not encoded");
  if (refine >= 0 || refine_ms > 0) {
    absl::StatusOr<cl::EncodeResult> result =
        (*client)->Encode(motionprior::tools::ToPoseSequence(*motion), {refine >= 0 ? refine : 1000, refine_ms});
    if (!result.ok()) return program::Fail(kProgram, result.status());
    std::printf("refined %lld steps in %.0f ms (%s): reconstruction MPJPE %.1f -> %.1f mm\n",
                (long long)result->report.refine_iterations, result->report.refine_milliseconds,
                result->report.stop_reason.c_str(), result->report.mpjpe_before_mm, result->report.mpjpe_after_mm);
    latents = std::move(result->latents);
  } else {
    latents = (*client)->Encode(motionprior::tools::ToPoseSequence(*motion));
  }
  if (!latents.ok()) return program::Fail(kProgram, latents.status());
  if (absl::Status s = motionprior::cli::WriteLatentsFile(output, *latents); !s.ok()) return program::Fail(kProgram, s);
  std::printf("%s: %lld frames (%.2f s) -> %s\n", motion->name.c_str(), (long long)motion->num_frames(),
              motion->duration(), output.c_str());
  return 0;
}
