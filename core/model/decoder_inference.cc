// MotionDecoderImpl::DecodeSparse: the decoder's inference path (decoder.h).
//
// The same arithmetic as forward() (decoder.cc), which stays the training
// path, reorganized for one motion at a time:
// - segmentation, masks and blend weights of every (primitive, timestamp)
//   pair are computed first, and the pairs whose weight is negligible are
//   dropped before the motion MLP runs;
// - the MLP runs on the kept pairs only, as one [pairs, width] matrix per
//   layer (per pass of up to 8,192 pairs);
// - the per-pair poses (rho_i applied to theta_i, gamma_i), the blend and the
//   Gram-Schmidt step are loops over those few thousand numbers, where the
//   training path spends several dozen tensor operations.
// tests/core/model/inference_path_test.cc checks it against forward().
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/model/decoder.h"
#include "core/model/vertical_turn.h"

namespace motionprior::model {
namespace {

constexpr int64_t kJoints = 20;
// Pairs per pass of the motion MLP: ~2,400 timestamps at ~3.4 pairs each; a
// pass's activations are 8 MB at width 256. The passes depend only on the
// motion's own pairs, so results stay independent of other requests.
constexpr int64_t kPairsPerPass = 8192;

// One evaluated (primitive, timestamp) pair.
struct Pair {
  int64_t primitive;
  int64_t frame;
  float weight;  // Blend weight, renormalized over the frame's kept pairs.
  float local;   // Segment-local time, clamped to [-1, 2] as in forward().
};

// (x, sin(2^k pi x), cos(2^k pi x)) for k < n into out[0 .. 2n], the layout
// of FourierFeatures (time_features.h).
void WriteFourierFeatures(float x, int64_t num_frequencies, float* out) {
  out[0] = x;
  for (int64_t k = 0; k < num_frequencies; ++k) {
    const float angle = x * (static_cast<float>(M_PI) * std::ldexp(1.0f, static_cast<int>(k)));
    out[1 + k] = std::sin(angle);
    out[1 + num_frequencies + k] = std::cos(angle);
  }
}

// The 6D rotation `six_d` (two 3-vectors) orthonormalized in place, as
// MatrixToSixD(SixDToMatrix(.)) does (geometry/rotations.h).
void Orthonormalize6D(float* six_d) {
  float* a1 = six_d;
  float* a2 = six_d + 3;
  const float n1 = std::max(std::sqrt(a1[0] * a1[0] + a1[1] * a1[1] + a1[2] * a1[2]), 1e-12f);
  for (int c = 0; c < 3; ++c) a1[c] /= n1;
  const float dot = a1[0] * a2[0] + a1[1] * a2[1] + a1[2] * a2[2];
  for (int c = 0; c < 3; ++c) a2[c] -= dot * a1[c];
  const float n2 = std::max(std::sqrt(a2[0] * a2[0] + a2[1] * a2[1] + a2[2] * a2[2]), 1e-12f);
  for (int c = 0; c < 3; ++c) a2[c] /= n2;
}

// The pairs worth evaluating, frame by frame: each frame's blend weights
// (Gaussian masks of `centre`, `half` over the m primitives, normalized),
// without those below `negligible_weight`, renormalized; every frame keeps at
// least its largest weight (>= 1 / m).
std::vector<Pair> KeptPairs(const float* t, int64_t n, int64_t m, const float* start, const float* centre,
                            const float* half, double negligible_weight) {
  std::vector<Pair> pairs;
  pairs.reserve(static_cast<size_t>(n) * 4);
  std::vector<float> log_g(m), weight(m);
  for (int64_t f = 0; f < n; ++f) {
    float largest = -INFINITY;
    for (int64_t i = 0; i < m; ++i) {
      const float u = (t[f] - centre[i]) / half[i];
      log_g[i] = -(u * u);
      largest = std::max(largest, log_g[i]);
    }
    float total = 0.0f;
    for (int64_t i = 0; i < m; ++i) total += weight[i] = std::exp(log_g[i] - largest);
    float kept = 0.0f;
    const size_t first = pairs.size();
    for (int64_t i = 0; i < m; ++i) {
      weight[i] /= total;
      if (weight[i] < negligible_weight) continue;
      const float local = std::clamp((t[f] - start[i]) / (2 * half[i]), -1.0f, 2.0f);
      pairs.push_back({i, f, weight[i], local});
      kept += weight[i];
    }
    for (size_t p = first; p < pairs.size(); ++p) pairs[p].weight /= kept;
  }
  return pairs;
}

// rho_i per primitive: its rotation about Y (cos, sin) and its translation,
// and the displacement normalization the decoder's outputs are scaled by.
struct RigidMaps {
  std::vector<float> cos_angle, sin_angle, offset;  // [m], [m], [m * 3]
  const float* mid;                                 // [3] translation centre
  const float* scale;                               // [3] translation scale
};

// Adds one pair's pose, rho_i applied, weighted by its blend weight, to its
// frame's rotations [20 * 6] and translation [3] (not yet orthonormalized).
void BlendPair(const Pair& pair, const float* row, const RigidMaps& rigid, float* frame_rotations,
               float* frame_translation) {
  constexpr float kIdentity[6] = {1, 0, 0, 0, 1, 0};
  const float c = rigid.cos_angle[pair.primitive], s = rigid.sin_angle[pair.primitive];
  float root[6];
  for (int k = 0; k < 6; ++k) root[k] = row[k] + kIdentity[k];
  float turned_root[6];
  TurnAboutVertical(c, s, root, turned_root);
  TurnAboutVertical(c, s, root + 3, turned_root + 3);
  for (int k = 0; k < 6; ++k) frame_rotations[k] += pair.weight * turned_root[k];
  for (int64_t k = 6; k < kJoints * 6; ++k) frame_rotations[k] += pair.weight * (row[k] + kIdentity[k % 6]);
  float raw_translation[3], turned_translation[3];
  for (int a = 0; a < 3; ++a) raw_translation[a] = rigid.mid[a] + rigid.scale[a] * row[kJoints * 6 + a];
  TurnAboutVertical(c, s, raw_translation, turned_translation);
  for (int a = 0; a < 3; ++a) {
    frame_translation[a] += pair.weight * (turned_translation[a] + rigid.offset[pair.primitive * 3 + a]);
  }
}

}  // namespace

SparseDecoderOutput MotionDecoderImpl::DecodeSparse(const torch::Tensor& z, const torch::Tensor& betas,
                                                    const torch::Tensor& log_duration, const torch::Tensor& tau,
                                                    const torch::Tensor& translation_centre,
                                                    const torch::Tensor& translation_scale,
                                                    double negligible_weight) {
  const int64_t m = options.num_primitives, n = tau.size(0), frequencies = options.num_frequencies;
  TORCH_CHECK_VALUE(z.dim() == 2 && z.size(0) == m && betas.dim() == 1 && tau.dim() == 1,
                    "DecodeSparse: expected z [", m, ", D], betas [S], tau [n]; got ", z.sizes(), ", ", betas.sizes(),
                    ", ", tau.sizes());
  // Conditioning and segmentation exactly as in forward().
  const torch::Tensor conditioning =
      torch::cat({z, betas.unsqueeze(0).expand({m, betas.size(0)}), log_duration.view({1, 1}).expand({m, 1})},
                 -1);  // [m, D + S + 1]
  auto [durations_batch, rigid_batch] = Segment(conditioning.unsqueeze(0));
  const torch::Tensor durations = durations_batch[0].contiguous();  // [m]
  const torch::Tensor rigid = rigid_batch[0].contiguous();          // [m, 4]: angle, translation
  const torch::Tensor code = motion_code_(conditioning);             // [m, width]

  // Masks: start Delta_i, centre c_i = Delta_i + delta_i / 2, half width
  // delta_i / 2, by forward()'s tensor operations: the high-frequency time
  // features of the local time amplify a last-bit difference in Delta_i about
  // a hundredfold.
  const torch::Tensor starts_t = (torch::cumsum(durations, -1) - durations).contiguous();
  const torch::Tensor centres_t = (starts_t + durations / 2).contiguous();
  const torch::Tensor half_t = (durations / 2).clamp_min(1e-4).contiguous();
  const float* start = starts_t.data_ptr<float>();
  const float* centre = centres_t.data_ptr<float>();
  const float* half = half_t.data_ptr<float>();

  const torch::Tensor tau_c = tau.to(torch::kFloat).contiguous();
  const float* t = tau_c.data_ptr<float>();
  const std::vector<Pair> pairs = KeptPairs(t, n, m, start, centre, half, negligible_weight);
  const int64_t num_pairs = static_cast<int64_t>(pairs.size());

  const torch::Tensor centre_c = translation_centre.to(torch::kFloat).contiguous();
  const torch::Tensor scale_c = translation_scale.to(torch::kFloat).contiguous();
  RigidMaps maps{std::vector<float>(m), std::vector<float>(m), std::vector<float>(m * 3), centre_c.data_ptr<float>(),
                 scale_c.data_ptr<float>()};
  const float* rho = rigid.data_ptr<float>();
  for (int64_t i = 0; i < m; ++i) {
    maps.cos_angle[i] = std::cos(rho[i * 4]);
    maps.sin_angle[i] = std::sin(rho[i * 4]);
    for (int c = 0; c < 3; ++c) maps.offset[i * 3 + c] = maps.scale[c] * rho[i * 4 + 1 + c];
  }
  SparseDecoderOutput result;
  result.rotations = torch::zeros({n, kJoints, 6}, torch::kFloat);
  result.translation = torch::zeros({n, 3}, torch::kFloat);
  float* rotations = result.rotations.data_ptr<float>();
  float* translation = result.translation.data_ptr<float>();

  // The motion MLP on the kept pairs, kPairsPerPass at a time (a long decode
  // keeps [pairs, width] activations of a few MB, not of hundreds), and the
  // blend of its outputs into their frames.
  const int64_t half_features = 1 + 2 * frequencies;
  for (int64_t begin = 0; begin < num_pairs; begin += kPairsPerPass) {
    const int64_t count = std::min(kPairsPerPass, num_pairs - begin);
    // [FourierFeatures(tau), FourierFeatures(local)] per pair.
    torch::Tensor features = torch::empty({count, 2 * half_features}, torch::kFloat);
    std::vector<int64_t> primitive_of_pair(count);
    float* feature_data = features.data_ptr<float>();
    for (int64_t p = 0; p < count; ++p) {
      const Pair& pair = pairs[begin + p];
      WriteFourierFeatures(t[pair.frame], frequencies, feature_data + p * 2 * half_features);
      WriteFourierFeatures(pair.local, frequencies, feature_data + p * 2 * half_features + half_features);
      primitive_of_pair[p] = pair.primitive;
    }
    torch::Tensor h = motion_time_(features);
    h.add_(code.index_select(0, torch::tensor(primitive_of_pair, torch::kLong)));
    torch::gelu_(h);
    for (const auto& layer : *motion_hidden_) {
      h = layer->as<torch::nn::Linear>()->forward(h);
      torch::gelu_(h);
    }
    const torch::Tensor out = motion_out_(h).contiguous();  // [count, 123]
    const float* out_data = out.data_ptr<float>();
    for (int64_t p = 0; p < count; ++p) {
      const Pair& pair = pairs[begin + p];
      BlendPair(pair, out_data + p * (kJoints * 6 + 3), maps, rotations + pair.frame * kJoints * 6,
                translation + pair.frame * 3);
    }
  }
  for (int64_t k = 0; k < n * kJoints; ++k) Orthonormalize6D(rotations + k * 6);
  result.evaluated_pairs = num_pairs;
  return result;
}

}  // namespace motionprior::model
