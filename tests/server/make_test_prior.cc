// make_test_prior: writes a test checkpoint (generated motion, a few Adam
// steps) and its body model, for the service benchmark and manual checks
// while the shipped models/prior.ckpt is not there:
//
//   make_test_prior --out /tmp/prior --body models/open_body.npz --m 8 --latent_dim 256
//       --width 128 --layers 3 --ff 512 --decoder_width 256        # the shipped architecture
//   motionprior-server --checkpoint /tmp/prior/tiny.ckpt --body_model /tmp/prior/body.npz
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>

#include "tests/support/tiny_prior.h"

int main(int argc, char** argv) {
  CLI::App app("make_test_prior: a small trained checkpoint for service checks");
  std::string out;
  motionprior::testing::TestPriorOptions options;
  options.model_version = "test-prior";
  options.model.num_betas = 8;
  app.add_option("--out", out, "output folder (tiny.ckpt + body.npz)")->required();
  app.add_option("--body", options.body_model_source, "body model .npz (default: the box test model, S = 4)");
  app.add_option("--m", options.model.num_primitives, "primitives");
  app.add_option("--latent_dim", options.model.latent_dim, "D");
  app.add_option("--width", options.model.model_dim, "transformer width");
  app.add_option("--layers", options.model.num_layers, "transformer layers");
  app.add_option("--heads", options.model.num_heads, "attention heads");
  app.add_option("--ff", options.model.feedforward_dim, "feed-forward width");
  app.add_option("--decoder_width", options.model.decoder_width, "decoder MLP width");
  app.add_option("--decoder_layers", options.model.decoder_layers, "decoder MLP hidden layers");
  app.add_option("--num_betas", options.model.num_betas, "S");
  app.add_option("--steps", options.adam_steps, "Adam steps");
  CLI11_PARSE(app, argc, argv);
  if (options.body_model_source.empty()) options.model.num_betas = 4;
  std::filesystem::create_directories(out);
  auto files = motionprior::testing::WriteTestPrior(out, options);
  if (!files.ok()) {
    std::fprintf(stderr, "make_test_prior: %s\n", std::string(files.status().message()).c_str());
    return 1;
  }
  std::printf("%s\n%s\n", files->checkpoint.c_str(), files->body_model.c_str());
  return 0;
}
