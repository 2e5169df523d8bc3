// motionprior-build-body-model: builds the open default body model from the
// CC0 MakeHuman data and writes it in the SMPL .npz layout.
//
//   motionprior-build-body-model --data ../shared/data/body --out models/open_body.npz
#include <CLI/CLI.hpp>
#include <cstdio>
#include <optional>
#include <string>

#include "core/body/body_model.h"
#include "core/body/makehuman/open_body_builder.h"
#include "tools/support/program.h"

constexpr char kProgram[] = "motionprior-build-body-model";

int main(int argc, char** argv) {
  namespace mh = motionprior::body::makehuman;
  mh::OpenBodyOptions options;
  std::string out = "models/open_body.npz";
  CLI::App app{"Builds the open SMPL-layout body model from the CC0 MakeHuman data."};
  app.add_option("--data", options.body_dir, "folder with makehuman/, mpfb2/, derived/")->capture_default_str();
  app.add_option("--out", out, "output .npz")->capture_default_str();
  app.add_option("--samples", options.num_samples, "shape samples for the PCA")->capture_default_str();
  app.add_option("--betas", options.num_betas, "shape components kept")->capture_default_str();
  app.add_option("--seed", options.seed, "sampler seed")->capture_default_str();
  app.add_option("--vertices", options.target_vertices, "mesh reduction target (0 = full mesh)")
      ->capture_default_str();
  app.add_option("--regressor-neighbours", options.regressor.num_neighbours,
                 "candidate vertices per joint for the J_regressor fit")
      ->capture_default_str();
  if (std::optional<int> exit = motionprior::program::ParseCommandLine(app, argc, argv)) return *exit;

  absl::StatusOr<mh::OpenBodyBuild> build = mh::BuildOpenBodyModel(options);
  if (!build.ok()) return motionprior::program::Fail(kProgram, build.status());
  std::printf("%s\n", build->summary.BriefReport().c_str());
  absl::StatusOr<motionprior::body::BodyModel> model =
      motionprior::body::BodyModel::Create(std::move(build->data), "open_body");
  if (!model.ok()) return motionprior::program::Fail(kProgram, model.status());
  if (absl::Status s = model->Save(out); !s.ok()) return motionprior::program::Fail(kProgram, s);
  std::printf("wrote %s (fingerprint %s)\n", out.c_str(), model->fingerprint().c_str());
  return 0;
}
