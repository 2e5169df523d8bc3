// motionprior-build-body-model: builds the open default body model from the
// CC0 MakeHuman data and writes it in the SMPL .npz layout.
//
//   motionprior-build-body-model --data ../shared/data/body --out models/open_body.npz
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "core/body/body_model.h"
#include "core/body/makehuman/open_body_builder.h"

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
  CLI11_PARSE(app, argc, argv);

  absl::StatusOr<mh::OpenBodyBuild> build = mh::BuildOpenBodyModel(options);
  if (!build.ok()) {
    std::fprintf(stderr, "error: %s\n", std::string(build.status().message()).c_str());
    return 1;
  }
  std::printf("%s\n", build->summary.BriefReport().c_str());
  absl::StatusOr<motionprior::body::BodyModel> model =
      motionprior::body::BodyModel::Create(std::move(build->data), "open_body");
  if (!model.ok()) {
    std::fprintf(stderr, "error: %s\n", std::string(model.status().message()).c_str());
    return 1;
  }
  if (absl::Status s = model->Save(out); !s.ok()) {
    std::fprintf(stderr, "error: %s\n", std::string(s.message()).c_str());
    return 1;
  }
  std::printf("wrote %s (fingerprint %s)\n", out.c_str(), model->fingerprint().c_str());
  return 0;
}
