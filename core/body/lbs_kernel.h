// File: lbs_kernel.h
//
// The fast CPU kernel of linear blend skinning: a differentiable op that skins
// rest vertices with per-frame joint transforms through SPARSE skinning
// weights (each vertex has only a few influencing joints: 2-4 in SMPL, up to
// ~6 in motionprior's open model, out of 24-52):
//
//   v[b, t, i] = M_bti * [x_bti; 1] + gamma_bt,   M_bti = sum_k w_ik * A[b, t, j_ik]
//
// with A the 3x4 skinning transforms (world_from_joint composed with the
// translation by -J_rest) and x the rest (shaped, posed-offset) vertices. The
// dense formulation (lbs.cc, LinearBlendSkinningReference) does the same with
// all J weights per vertex; this one does 12 multiply-adds per influence plus
// 12 per vertex, in one pass over the output, parallel over frames.
//
// Backward gives gradients with respect to x, A and gamma (hence theta and,
// through the joints and shapedirs, beta). It is first-order only: the
// gradients it returns are not themselves differentiable (no double
// backward), which no motionprior loss needs.
//
//   const SparseSkinningWeights w = SparseSkinningWeights::FromDense(weights);
//   at::Tensor v = SkinVertices(rest, transforms, translation, w);
#ifndef MOTIONPRIOR_CORE_BODY_LBS_KERNEL_H_
#define MOTIONPRIOR_CORE_BODY_LBS_KERNEL_H_

#include <ATen/core/Tensor.h>

#include <cstdint>

namespace motionprior::body {

// Skinning weights in compressed-row form: vertex i's influences are
// joints[offsets[i] .. offsets[i+1]) with weights[same range]. Only exactly
// nonzero dense weights are kept, so skinning with them equals the dense sum.
struct SparseSkinningWeights {
  at::Tensor offsets;  // int32 [V + 1], offsets[0] = 0.
  at::Tensor joints;   // int32 [nnz], joint index of each influence.
  at::Tensor weights;  // [nnz], float32 or float64 (the dtype of the dense weights).
  int64_t num_joints = 0;

  // Builds the sparse form of dense weights [V, J] (float or double, CPU).
  static SparseSkinningWeights FromDense(const at::Tensor& dense);

  bool defined() const { return offsets.defined(); }
  int64_t num_vertices() const { return offsets.defined() ? offsets.size(0) - 1 : 0; }
  // The largest number of influences of any vertex.
  int64_t max_influences() const;
};

// Skins vertices (differentiable in rest_vertices, transforms, translation).
//   rest_vertices [B, T', V, 3] with T' = 1 (shared by every frame: no pose
//                 correctives) or T' = T;
//   transforms    [B, T, J, 3, 4], the skinning transforms A;
//   translation   [B, T, 3], gamma;
//   weights       with weights.weights of the same dtype as the tensors.
// Returns v [B, T, V, 3]. All tensors on the CPU, float32 or float64. Throws
// c10::Error on mismatched shapes or dtypes.
at::Tensor SkinVertices(const at::Tensor& rest_vertices, const at::Tensor& transforms, const at::Tensor& translation,
                        const SparseSkinningWeights& weights);

// The instruction set the kernel runs with: "avx2+fma" where the CPU has
// both, else "baseline" (x86-64 SSE2, or the compiler's default elsewhere).
const char* SkinningKernelIsa();

// Makes the kernel use its baseline code even where AVX2 is available, so
// tests cover both paths on one machine. Not for production use.
void ForceBaselineSkinningKernel(bool force);

}  // namespace motionprior::body

#endif  // MOTIONPRIOR_CORE_BODY_LBS_KERNEL_H_
