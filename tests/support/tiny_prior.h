// File: tiny_prior.h
//
// Fixtures for the service tests: a tiny motion prior (m = 4, D = 16, one
// transformer layer) trained for a few Adam steps on generated motion and
// saved as a real checkpoint, with the box body model beside it, so that the
// server loads them exactly as it loads the shipped model.
#ifndef MOTIONPRIOR_TESTS_SUPPORT_TINY_PRIOR_H_
#define MOTIONPRIOR_TESTS_SUPPORT_TINY_PRIOR_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "core/model/options.h"
#include "core/motion/body_motion.h"

namespace motionprior::testing {

struct TinyPriorFiles {
  std::string checkpoint;  // <dir>/tiny.ckpt
  std::string body_model;  // <dir>/box.npz
};

// m = 4, D = 16, d = 32, 1 layer, 2 heads, ff 64, decoder 2 x 64, S = 4.
model::MotionPriorOptions TinyPriorOptions();

struct TestPriorOptions {
  model::MotionPriorOptions model = TinyPriorOptions();
  // Adam steps on generated motion before saving (0: random weights).
  int adam_steps = 5;
  // Body model .npz to copy beside the checkpoint; empty: the box model.
  std::string body_model_source;
  std::string model_version = "test-tiny-1";
};

// Trains and writes the checkpoint and its body model into `dir`.
absl::StatusOr<TinyPriorFiles> WriteTestPrior(const std::string& dir, const TestPriorOptions& options);
// WriteTestPrior with the tiny architecture and the box body model.
absl::StatusOr<TinyPriorFiles> WriteTinyPrior(const std::string& dir, int adam_steps = 5);

// A tiny learned sequence prior (d = 32, one layer, 2 components) for the
// checkpoint in `prior`, fitted for `adam_steps` steps to latents drawn from a
// correlated chain, saved as <dir>/sequence.ckpt; returns its path.
absl::StatusOr<std::string> WriteTinySequencePrior(const std::string& dir, const TinyPriorFiles& prior,
                                                   int adam_steps = 20);

// A smooth generated motion: `frames` frames at `fps`, every modelled joint
// swinging about its own axis, the root walking forward; betas [4]. `seed`
// changes phases and amplitudes.
motion::BodyMotion MakeTestMotion(int64_t frames, double fps, uint64_t seed = 0);

}  // namespace motionprior::testing

#endif  // MOTIONPRIOR_TESTS_SUPPORT_TINY_PRIOR_H_
