// The tiny architecture of the model tests (m = 4, D = 16, d = 32, one
// transformer layer, decoder 2 x 64, S = 4): trains and runs in milliseconds.
#ifndef MOTIONPRIOR_TESTS_CORE_MODEL_TINY_OPTIONS_H_
#define MOTIONPRIOR_TESTS_CORE_MODEL_TINY_OPTIONS_H_

#include "core/model/options.h"

namespace motionprior::testing {

inline model::MotionPriorOptions TinyModelOptions() {
  model::MotionPriorOptions o;
  o.num_primitives = 4;
  o.latent_dim = 16;
  o.model_dim = 32;
  o.num_layers = 1;
  o.num_heads = 2;
  o.feedforward_dim = 64;
  o.decoder_width = 64;
  o.decoder_layers = 2;
  o.num_betas = 4;
  o.dropout = 0.0;
  return o;
}

}  // namespace motionprior::testing

#endif  // MOTIONPRIOR_TESTS_CORE_MODEL_TINY_OPTIONS_H_
