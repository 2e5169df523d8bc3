// motionprior-build-corpus: manifest (+ AMASS files) -> one corpus .npz.
//
//   motionprior-build-corpus --manifest ../shared/data/mocap/manifest.csv
//       --model models/open_body.npz --out build/corpus_v2.npz
//
// Imports and retargets every row (progress bar on stderr), splits by subject
// (same-take rows and linked subjects together), resamples to --fps, writes
// the corpus and prints clips/minutes per split and rig, the retargeting
// quality per rig and the skipped files with their reasons.
#include <malloc.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "core/body/body_model.h"
#include "core/io/plain_files.h"
#include "core/motion/corpus.h"
#include "core/motion/corpus_builder.h"
#include "core/motion/resample.h"
#include "tools/support/program.h"

namespace mm = motionprior::motion;

namespace {

namespace program = motionprior::program;
constexpr char kProgram[] = "motionprior-build-corpus";

std::vector<std::string> SplitList(const std::string& s) {
  return absl::StrSplit(s, ',', absl::SkipWhitespace());
}

// --compact: the same clips and splits in a smaller file.
int CompactCorpus(const std::string& from, const std::string& to, double fps) {
  if (to.empty()) return program::Fail(kProgram, absl::InvalidArgumentError("--compact needs --out"));
  auto corpus = mm::LoadCorpus(from);
  if (!corpus.ok()) return program::Fail(kProgram, corpus.status());
  if (fps > 0 && fps != corpus->fps) {
    for (mm::BodyMotion& clip : corpus->clips) {
      auto resampled = mm::ResampleToFps(clip, fps);
      if (!resampled.ok()) {
        return program::Fail(kProgram, absl::Status(resampled.status().code(),
                                                    absl::StrCat(clip.name, ": ", resampled.status().message())));
      }
      clip = *std::move(resampled);
    }
    corpus->fps = fps;
  }
  if (absl::Status written = mm::WriteCorpus(*corpus, to, {.quantize_rotations = true}); !written.ok()) {
    return program::Fail(kProgram, written);
  }
  std::error_code error;
  std::printf("%s: %zu clips at %s, %.1f MB\n", to.c_str(), corpus->clips.size(),
              corpus->fps > 0 ? absl::StrCat(corpus->fps, " fps").c_str() : "their rates",
              static_cast<double>(std::filesystem::file_size(to, error)) / 1e6);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  CLI::App app{"Build the motionprior training corpus from a mocap manifest"};
  mm::CorpusBuildOptions options;
  options.manifest_path = "../shared/data/mocap/manifest.csv";
  std::string model_path = "models/open_body.npz";
  std::string out_path = "build/corpus_v2.npz";
  std::string validation = absl::StrJoin(mm::CorpusBuildOptions().validation_subjects, ","), test,
              links = "CMU:60=CMU:61", amass_dir;
  bool no_fit_betas = false;
  std::string inspect, quality_csv;
  app.add_option("--manifest", options.manifest_path, "manifest CSV (empty: none)");
  app.add_option("--data-dir", options.data_dir, "folder of the manifest's paths (default: the manifest's folder)");
  app.add_option("--model", model_path, "body model .npz (SMPL layout)");
  app.add_option("--joint-maps", options.joint_map_dir, "folder of <rig>.json joint maps");
  app.add_option("--out", out_path, "corpus file to write");
  app.add_option("--fps", options.fps, "corpus frame rate (0: native rates)");
  app.add_option("--validation-subjects", validation, "comma-separated dataset:subject keys held out for validation");
  app.add_option("--test-subjects", test, "comma-separated dataset:subject keys held out for test");
  app.add_option("--link-subjects", links, "comma-separated a=b pairs of subjects kept in one split");
  app.add_option("--amass-dir", amass_dir, "folder searched (recursively) for AMASS .npz files to add");
  app.add_option("--max-clips", options.max_clips, "import at most this many rows (0: all)");
  app.add_option("--num-betas", options.retarget.num_betas, "shape coefficients per clip");
  app.add_flag("--no-fit-betas", no_fit_betas, "keep beta = 0 instead of fitting bone lengths");
  app.add_option("--quality-csv", quality_csv, "write every clip's retargeting error (degrees) to this CSV");
  app.add_flag("--assess-quality", options.assess_quality,
               "judge every retargeted clip (feet against the source's contacts, joint limits, rotation jumps) into "
               "the report and --quality-csv; skins every source frame (minutes)");
  app.add_option("--inspect", inspect, "load this corpus file, print its splits and the load time, and exit");
  std::string compact;
  app.add_option("--compact", compact,
                 "rewrite this corpus file to --out with int16 rotations, resampled when --fps differs from its rate (the corpus "
                 "the GPU training script carries), and exit");
  if (std::optional<int> exit = motionprior::program::ParseCommandLine(app, argc, argv)) return *exit;
  if (!compact.empty()) return CompactCorpus(compact, out_path, options.fps);
  if (!inspect.empty()) {
    const auto start = std::chrono::steady_clock::now();
    auto corpus = mm::LoadCorpus(inspect);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!corpus.ok()) return program::Fail(kProgram, corpus.status());
    std::printf("%s: %zu clips, body model %s, fps %g, loaded in %.2f s\n", inspect.c_str(), corpus->clips.size(),
                corpus->body_model.c_str(), corpus->fps, seconds);
    for (mm::Split split : {mm::Split::kTrain, mm::Split::kValidation, mm::Split::kTest}) {
      std::printf("  %-10s %4zu clips %8lld frames %7.2f min\n", mm::SplitName(split), corpus->Indices(split).size(),
                  static_cast<long long>(corpus->Frames(split)), corpus->Minutes(split));
    }
    return 0;
  }
  options.retarget.fit_betas = !no_fit_betas;
  options.amass.num_betas = options.retarget.num_betas;
  options.validation_subjects = SplitList(validation);
  options.test_subjects = SplitList(test);
  options.linked_subjects.clear();
  for (const std::string& pair : SplitList(links)) {
    std::vector<std::string> ab = absl::StrSplit(pair, '=');
    if (ab.size() != 2) {
      return program::Fail(kProgram,
                           absl::InvalidArgumentError(absl::StrCat("--link-subjects: '", pair, "' is not a=b")));
    }
    options.linked_subjects.emplace_back(ab[0], ab[1]);
  }
  if (!amass_dir.empty()) {
    std::error_code error;
    for (const auto& e : std::filesystem::recursive_directory_iterator(amass_dir, error)) {
      if (e.path().extension() == ".npz") options.amass_files.push_back(e.path().string());
    }
    std::sort(options.amass_files.begin(), options.amass_files.end());
  }
  auto model = motionprior::body::BodyModel::Load(model_path);
  if (!model.ok()) return program::Fail(kProgram, model.status());
  mm::CorpusBuildSummary summary;
  program::ProgressBar bar;
  auto corpus =
      mm::BuildCorpus(options, *model, &summary, [&](int64_t done, int64_t total, const std::string& current) {
        bar.Update(total > 0 ? static_cast<double>(done) / total : 1.0, absl::StrFormat("%4lld/%lld", done, total),
                   current.substr(0, 48));
        if (done == total) bar.Done();
      });
  if (!corpus.ok()) {
    std::fprintf(stderr, "%s", summary.BriefReport().c_str());
    return program::Fail(kProgram, corpus.status());
  }
  std::error_code error;
  if (std::filesystem::path(out_path).has_parent_path()) {
    std::filesystem::create_directories(std::filesystem::path(out_path).parent_path(), error);
  }
  if (absl::Status s = mm::WriteCorpus(*corpus, out_path); !s.ok()) return program::Fail(kProgram, s);
  std::printf("wrote %s: %zu clips at %s, body model %s\n", out_path.c_str(), corpus->clips.size(),
              options.fps > 0 ? (std::to_string(options.fps) + " fps").c_str() : "native fps",
              corpus->body_model.c_str());
  std::printf("%s", summary.BriefReport().c_str());
  if (!quality_csv.empty()) {
    if (absl::Status s = motionprior::io::WriteTextFile(quality_csv, summary.QualityCsv()); !s.ok()) {
      return program::Fail(kProgram, s);
    }
    std::printf("wrote %s\n", quality_csv.c_str());
  }
  return 0;
}
