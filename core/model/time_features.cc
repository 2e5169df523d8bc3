#include "core/model/time_features.h"

#include <ATen/ATen.h>
#include <c10/util/Exception.h>

#include <cmath>

namespace motionprior::model {

at::Tensor SinusoidalEncoding(const at::Tensor& tau, int64_t dim, double min_cycles, double max_cycles) {
  TORCH_CHECK_VALUE(dim > 0 && dim % 2 == 0, "sinusoidal encoding size must be even, got ", dim);
  TORCH_CHECK_VALUE(min_cycles > 0 && max_cycles >= min_cycles, "sinusoidal encoding: bad cycle range ", min_cycles,
                    " .. ", max_cycles);
  const int64_t half = dim / 2;
  // 2*pi*f with f from min_cycles to max_cycles, geometric.
  const at::Tensor exponents = at::arange(half, tau.options()) / std::max<int64_t>(1, half - 1);
  const at::Tensor freqs = 2.0 * M_PI * min_cycles * at::pow(max_cycles / min_cycles, exponents);
  const at::Tensor angles = tau.unsqueeze(-1) * freqs;
  return at::cat({angles.sin(), angles.cos()}, -1);
}

at::Tensor FourierFeatures(const at::Tensor& x, int64_t num_frequencies) {
  const at::Tensor freqs = M_PI * at::pow(2.0, at::arange(num_frequencies, x.options()));
  const at::Tensor angles = x.unsqueeze(-1) * freqs;
  return at::cat({x.unsqueeze(-1), angles.sin(), angles.cos()}, -1);
}

}  // namespace motionprior::model
