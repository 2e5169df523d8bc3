// File: time_features.h
//
// Continuous encodings of time used by the encoder and the decoder:
// - SinusoidalEncoding: transformer-style sin/cos of tau at geometrically
//   spaced frequencies, for any real tau (no frame index needed), so inputs
//   can sit at arbitrary, non-uniform timestamps.
// - FourierFeatures: (x, sin(2^k pi x), cos(2^k pi x)) for k < n, which lets
//   the decoder MLP represent fast motion.
#ifndef MOTIONPRIOR_CORE_MODEL_TIME_FEATURES_H_
#define MOTIONPRIOR_CORE_MODEL_TIME_FEATURES_H_

#include <ATen/core/Tensor.h>

#include <cstdint>

namespace motionprior::model {

// tau [...] -> [..., dim]; dim must be even. The dim / 2 frequencies are
// spaced geometrically from `min_cycles` to `max_cycles` cycles per unit of
// tau (defaults: 1 .. 1000, what the completion's encoder uses; the motion
// encoder takes its range from MotionPriorOptions).
at::Tensor SinusoidalEncoding(const at::Tensor& tau, int64_t dim, double min_cycles = 1.0, double max_cycles = 1000.0);

// x [...] -> [..., 1 + 2n].
at::Tensor FourierFeatures(const at::Tensor& x, int64_t num_frequencies);
inline int64_t FourierFeatureSize(int64_t num_frequencies) { return 1 + 2 * num_frequencies; }

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_TIME_FEATURES_H_
