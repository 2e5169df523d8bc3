#include "core/body/lbs_kernel.h"

#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <torch/csrc/autograd/custom_function.h>

#include <sys/mman.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <vector>

// Each kernel entry point is compiled twice, for AVX2 + FMA and for the
// x86-64 baseline, and picked at run time by what the CPU supports: the
// binary runs on any x86-64 and still gets 256-bit FMA where available.
// (GCC's target_clones("arch=haswell") would test for an Intel Haswell *model*
// and pick the baseline on AMD EPYC; hence the explicit feature test.)
#if defined(__GNUC__) && defined(__x86_64__)
#define MP_LBS_HAVE_AVX2 1
#define MP_LBS_AVX2_TARGET __attribute__((target("avx2,fma")))
#else
#define MP_LBS_HAVE_AVX2 0
#endif
#define MP_LBS_INLINE __attribute__((always_inline)) inline

namespace motionprior::body {
namespace {

// Four lanes of S: one column (or row) of a 3x4 transform, padded with a zero
// lane, so a transform is 4 vector registers and a blend is 4 multiply-adds.
template <typename S>
struct Lanes;
// V8 holds two columns side by side: one 256-bit register for float.
template <>
struct Lanes<float> {
  typedef float V4 __attribute__((vector_size(16)));
  typedef float V8 __attribute__((vector_size(32)));
};
template <>
struct Lanes<double> {
  typedef double V4 __attribute__((vector_size(32)));
  typedef double V8 __attribute__((vector_size(64)));
};

// A zeroed array of n lane vectors, 64-byte aligned. (std::vector of a
// vector-extension type in a template gets plain operator new, 16-byte
// aligned, while AVX code assumes 32.)
template <typename V>
class LaneBuffer {
 public:
  explicit LaneBuffer(int64_t n) : bytes_(n * sizeof(V) + kAlign, 0) {
    const auto p = reinterpret_cast<uintptr_t>(bytes_.data());
    data_ = reinterpret_cast<V*>((p + kAlign - 1) & ~uintptr_t{kAlign - 1});
    size_ = n;
  }
  V* data() { return data_; }
  const V* data() const { return data_; }
  void Zero() { std::memset(static_cast<void*>(data_), 0, size_ * sizeof(V)); }

 private:
  static constexpr size_t kAlign = 64;
  std::vector<unsigned char> bytes_;
  V* data_ = nullptr;
  int64_t size_ = 0;
};

// Raw views of the op's inputs. Frames are flattened: f = b * T + t.
template <typename S>
struct KernelArgs {
  const S* rest = nullptr;         // [B, rest_frames, V, 3]
  const S* transforms = nullptr;   // [B * T, J, 3, 4]
  const S* translation = nullptr;  // [B * T, 3]
  const int32_t* offsets = nullptr;
  const int32_t* joints = nullptr;
  const S* weights = nullptr;
  int64_t frames = 0;       // T
  int64_t rest_frames = 0;  // 1 or T
  int64_t num_vertices = 0;
  int64_t num_joints = 0;

  const S* RestOfFrame(int64_t f) const {
    const int64_t b = f / frames, t = f % frames;
    return rest + (b * rest_frames + (rest_frames == 1 ? 0 : t)) * num_vertices * 3;
  }
};

// Loads 3 scalars into lanes 0..2 (lane 3 = 0).
template <typename S>
MP_LBS_INLINE typename Lanes<S>::V4 Load3(const S* p) {
  return typename Lanes<S>::V4{p[0], p[1], p[2], S(0)};
}

// Stores lanes 0..2. `may_spill`: the slot after p[2] belongs to a vertex
// written later by the same loop, so one full-width store is allowed.
template <typename S>
MP_LBS_INLINE void Store3(S* p, const typename Lanes<S>::V4& v, bool may_spill) {
  if (may_spill) {
    std::memcpy(p, &v, sizeof(v));
  } else {
    p[0] = v[0];
    p[1] = v[1];
    p[2] = v[2];
  }
}

// pairs[2j] = (column 0 | column 1) of A_j, pairs[2j + 1] = (column 2 |
// translation), so blending a transform is 2 multiply-adds of 8 lanes.
template <typename S>
MP_LBS_INLINE void TransformColumnPairs(const S* a, int64_t num_joints, typename Lanes<S>::V8* pairs) {
  using V8 = typename Lanes<S>::V8;
  for (int64_t j = 0; j < num_joints; ++j, a += 12) {
    pairs[2 * j] = V8{a[0], a[4], a[8], S(0), a[1], a[5], a[9], S(0)};
    pairs[2 * j + 1] = V8{a[2], a[6], a[10], S(0), a[3], a[7], a[11], S(0)};
  }
}

template <typename S>
MP_LBS_INLINE void ForwardFrames(const KernelArgs<S>& args, S* out, int64_t f_begin, int64_t f_end) {
  using V4 = typename Lanes<S>::V4;
  using V8 = typename Lanes<S>::V8;
  const int64_t nv = args.num_vertices;
  // Locals, so the compiler need not reload them after every output store.
  const int32_t* const offsets = args.offsets;
  const int32_t* const joints = args.joints;
  const S* const weights = args.weights;
  LaneBuffer<V8> pairs(2 * args.num_joints);
  for (int64_t f = f_begin; f < f_end; ++f) {
    TransformColumnPairs(args.transforms + f * args.num_joints * 12, args.num_joints, pairs.data());
    const V4 gamma = Load3(args.translation + 3 * f);
    const S* x = args.RestOfFrame(f);
    S* o = out + f * nv * 3;
    const V8* blocks = pairs.data();
    for (int64_t v = 0; v < nv; ++v) {
      V8 m01 = {}, m23 = {};
      for (int32_t i = offsets[v], end = offsets[v + 1]; i < end; ++i) {
        const V8* c = blocks + 2 * joints[i];
        const S w = weights[i];
        m01 += w * c[0];
        m23 += w * c[1];
      }
      const S x0 = x[3 * v], x1 = x[3 * v + 1], x2 = x[3 * v + 2];
      // (M_0 x0 | M_1 x1) + (M_2 x2 | M_3), then the two halves summed.
      const V8 p = m01 * V8{x0, x0, x0, x0, x1, x1, x1, x1} + m23 * V8{x2, x2, x2, x2, S(1), S(1), S(1), S(1)};
      const V4 lo = __builtin_shufflevector(p, p, 0, 1, 2, 3);
      const V4 hi = __builtin_shufflevector(p, p, 4, 5, 6, 7);
      Store3(o + 3 * v, lo + hi + gamma, v + 1 < nv);
    }
  }
}

// Outputs of the backward pass for a range of frames; null = not wanted.
template <typename S>
struct BackwardOut {
  S* transforms = nullptr;   // [B * T, J, 3, 4], written.
  S* translation = nullptr;  // [B * T, 3], written.
  S* rest = nullptr;         // rest_frames == T: [B * T, V, 3], written;
                             // rest_frames == 1: [B - rest_first_sequence, V, 3], accumulated.
  int64_t rest_first_sequence = 0;
};

// For one frame, with g = dL/dv and x~ = [x; 1]:
//   dL/dA_j   = sum_i w_ij g_i x~_i^T,   dL/dgamma = sum_i g_i,
//   dL/dx_i   = (sum_k w_ik R_jk)^T g_i   (R = the 3x3 part of A).
template <typename S, bool kTransforms, bool kRest>
MP_LBS_INLINE void BackwardFrames(const KernelArgs<S>& args, const S* grad, const BackwardOut<S>& out,
                                  int64_t f_begin, int64_t f_end) {
  using V4 = typename Lanes<S>::V4;
  const int64_t nv = args.num_vertices, nj = args.num_joints;
  const int32_t* const offsets = args.offsets;
  const int32_t* const joints = args.joints;
  const S* const weights = args.weights;
  LaneBuffer<V4> rows(3 * nj), grad_columns(4 * nj);
  for (int64_t f = f_begin; f < f_end; ++f) {
    const S* a = args.transforms + f * nj * 12;
    for (int64_t j = 0; j < 3 * nj; ++j) rows.data()[j] = V4{a[4 * j], a[4 * j + 1], a[4 * j + 2], S(0)};
    grad_columns.Zero();
    const S* x = args.RestOfFrame(f);
    const S* g = grad + f * nv * 3;
    const int64_t t = f % args.frames;
    S* gx = nullptr;
    if (kRest) {
      gx = out.rest + (args.rest_frames == 1 ? f / args.frames - out.rest_first_sequence : f) * nv * 3;
    }
    V4 gamma0 = {}, gamma1 = {};
    for (int64_t v = 0; v < nv; ++v) {
      const V4 gv = Load3(g + 3 * v);
      const S x0 = x[3 * v], x1 = x[3 * v + 1], x2 = x[3 * v + 2];
      const V4 outer0 = gv * x0, outer1 = gv * x1, outer2 = gv * x2;
      V4 r0 = {}, r1 = {}, r2 = {};
      for (int32_t i = offsets[v], end = offsets[v + 1]; i < end; ++i) {
        const int32_t j = joints[i];
        const S w = weights[i];
        if (kTransforms) {
          V4* gc = grad_columns.data() + 4 * j;
          gc[0] += w * outer0;
          gc[1] += w * outer1;
          gc[2] += w * outer2;
          gc[3] += w * gv;
        }
        if (kRest) {
          const V4* r = rows.data() + 3 * j;
          r0 += w * r[0];
          r1 += w * r[1];
          r2 += w * r[2];
        }
      }
      if (v & 1) {
        gamma1 += gv;
      } else {
        gamma0 += gv;
      }
      if (kRest) {
        const V4 d = gv[0] * r0 + gv[1] * r1 + gv[2] * r2;
        if (args.rest_frames == 1 && t != 0) {
          // Frames of one sequence share its rest vertices: sum their terms.
          // Lane 3 of d is 0, so a full-width read-add-write leaves the
          // next vertex's x unchanged.
          if (v + 1 < nv) {
            V4 sum;
            std::memcpy(&sum, gx + 3 * v, sizeof(sum));
            sum += d;
            std::memcpy(gx + 3 * v, &sum, sizeof(sum));
          } else {
            Store3(gx + 3 * v, Load3(gx + 3 * v) + d, false);
          }
        } else {
          Store3(gx + 3 * v, d, v + 1 < nv);
        }
      }
    }
    if (out.translation != nullptr) {
      const V4 sum = gamma0 + gamma1;
      for (int a3 = 0; a3 < 3; ++a3) out.translation[3 * f + a3] = sum[a3];
    }
    if (kTransforms) {
      S* ga = out.transforms + f * nj * 12;
      for (int64_t j = 0; j < nj; ++j) {
        for (int row = 0; row < 3; ++row) {
          for (int c = 0; c < 4; ++c) ga[12 * j + 4 * row + c] = grad_columns.data()[4 * j + c][row];
        }
      }
    }
  }
}

template <typename S>
MP_LBS_INLINE void BackwardDispatch(const KernelArgs<S>& args, const S* grad, const BackwardOut<S>& out,
                                    int64_t f_begin, int64_t f_end) {
  if (out.transforms != nullptr && out.rest != nullptr) {
    BackwardFrames<S, true, true>(args, grad, out, f_begin, f_end);
  } else if (out.transforms != nullptr) {
    BackwardFrames<S, true, false>(args, grad, out, f_begin, f_end);
  } else if (out.rest != nullptr) {
    BackwardFrames<S, false, true>(args, grad, out, f_begin, f_end);
  } else {
    BackwardFrames<S, false, false>(args, grad, out, f_begin, f_end);
  }
}

std::atomic<bool> force_baseline{false};

bool UseAvx2() {
#if MP_LBS_HAVE_AVX2
  static const bool supported = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return supported && !force_baseline.load(std::memory_order_relaxed);
#else
  return false;
#endif
}

// The entry points, once per instruction set.
template <typename S>
void ForwardBaseline(const KernelArgs<S>& args, S* out, int64_t begin, int64_t end) {
  ForwardFrames(args, out, begin, end);
}
template <typename S>
void BackwardBaseline(const KernelArgs<S>& args, const S* grad, const BackwardOut<S>& out, int64_t begin,
                      int64_t end) {
  BackwardDispatch(args, grad, out, begin, end);
}
#if MP_LBS_HAVE_AVX2
template <typename S>
MP_LBS_AVX2_TARGET void ForwardAvx2(const KernelArgs<S>& args, S* out, int64_t begin, int64_t end) {
  ForwardFrames(args, out, begin, end);
}
template <typename S>
MP_LBS_AVX2_TARGET void BackwardAvx2(const KernelArgs<S>& args, const S* grad, const BackwardOut<S>& out,
                                     int64_t begin, int64_t end) {
  BackwardDispatch(args, grad, out, begin, end);
}
#endif

template <typename S>
void RunForward(const KernelArgs<S>& args, S* out, int64_t begin, int64_t end) {
#if MP_LBS_HAVE_AVX2
  if (UseAvx2()) return ForwardAvx2(args, out, begin, end);
#endif
  ForwardBaseline(args, out, begin, end);
}
template <typename S>
void RunBackward(const KernelArgs<S>& args, const S* grad, const BackwardOut<S>& out, int64_t begin, int64_t end) {
#if MP_LBS_HAVE_AVX2
  if (UseAvx2()) return BackwardAvx2(args, grad, out, begin, end);
#endif
  BackwardBaseline(args, grad, out, begin, end);
}

// A fresh output of 100+ MB costs one page fault per 4 KiB on first write,
// which took as long as the skinning itself; transparent huge pages (where
// the system allows them on request) make that one fault per 2 MiB.
void AdviseHugePages(const at::Tensor& t) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr uintptr_t kHuge = uintptr_t{2} << 20;
  const auto begin = reinterpret_cast<uintptr_t>(t.data_ptr());
  const uintptr_t first = (begin + kHuge - 1) & ~(kHuge - 1);
  const uintptr_t last = (begin + t.nbytes()) & ~(kHuge - 1);
  if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);  // advisory only
#else
  (void)t;
#endif
}

// Inputs are contiguous and checked by SkinVertices.
template <typename S>
KernelArgs<S> MakeArgs(const at::Tensor& rest, const at::Tensor& transforms, const at::Tensor& translation,
                       const at::Tensor& offsets, const at::Tensor& joints, const at::Tensor& weights) {
  KernelArgs<S> args;
  args.rest = rest.data_ptr<S>();
  args.transforms = transforms.data_ptr<S>();
  args.translation = translation.data_ptr<S>();
  args.offsets = offsets.data_ptr<int32_t>();
  args.joints = joints.data_ptr<int32_t>();
  args.weights = weights.data_ptr<S>();
  args.frames = transforms.size(1);
  args.rest_frames = rest.size(1);
  args.num_vertices = rest.size(2);
  args.num_joints = transforms.size(2);
  return args;
}

template <typename S>
at::Tensor Forward(const at::Tensor& rest, const at::Tensor& transforms, const at::Tensor& translation,
                   const at::Tensor& offsets, const at::Tensor& joints, const at::Tensor& weights) {
  const KernelArgs<S> args = MakeArgs<S>(rest, transforms, translation, offsets, joints, weights);
  at::Tensor out = at::empty({transforms.size(0), args.frames, args.num_vertices, 3}, rest.options());
  AdviseHugePages(out);
  S* o = out.data_ptr<S>();
  at::parallel_for(0, transforms.size(0) * args.frames, 1,
                   [&](int64_t begin, int64_t end) { RunForward(args, o, begin, end); });
  return out;
}

// Returns {d rest, d transforms, d translation}, undefined where not needed.
template <typename S>
std::vector<at::Tensor> Backward(const at::Tensor& grad, const at::Tensor& rest, const at::Tensor& transforms,
                                 const at::Tensor& offsets, const at::Tensor& joints, const at::Tensor& weights,
                                 bool need_rest, bool need_transforms, bool need_translation) {
  const at::Tensor dummy_translation = at::zeros({1}, rest.options());
  const KernelArgs<S> args = MakeArgs<S>(rest, transforms, dummy_translation, offsets, joints, weights);
  const int64_t batch = transforms.size(0), frames = args.frames, total = batch * frames;
  at::Tensor grad_rest, grad_transforms, grad_translation;
  if (need_transforms) grad_transforms = at::empty(transforms.sizes(), transforms.options());
  if (need_translation) grad_translation = at::empty({batch, frames, 3}, transforms.options());
  const bool shared_rest = args.rest_frames == 1;
  if (need_rest && !shared_rest) {
    grad_rest = at::empty(rest.sizes(), rest.options());
    AdviseHugePages(grad_rest);
  }

  // Contiguous frame ranges, one per task. With a shared rest pose each task
  // sums its frames' terms into its own buffer of the sequences it touches;
  // the buffers are added up afterwards.
  const int64_t tasks = std::max<int64_t>(1, std::min<int64_t>(at::get_num_threads(), total));
  std::vector<at::Tensor> buffers(tasks);
  auto task_begin = [&](int64_t task) { return total * task / tasks; };
  at::parallel_for(0, tasks, 1, [&](int64_t first, int64_t last) {
    for (int64_t task = first; task < last; ++task) {
      const int64_t begin = task_begin(task), end = task_begin(task + 1);
      if (begin == end) continue;
      BackwardOut<S> out;
      if (need_transforms) out.transforms = grad_transforms.data_ptr<S>();
      if (need_translation) out.translation = grad_translation.data_ptr<S>();
      if (need_rest && shared_rest) {
        out.rest_first_sequence = begin / frames;
        buffers[task] = at::empty({(end - 1) / frames - begin / frames + 1, args.num_vertices, 3}, rest.options());
        // Frames with t != 0 accumulate; a task that starts mid-sequence
        // needs its first buffer row zeroed.
        if (begin % frames != 0) buffers[task][0].zero_();
        out.rest = buffers[task].data_ptr<S>();
      } else if (need_rest) {
        out.rest = grad_rest.data_ptr<S>();
      }
      RunBackward(args, grad.data_ptr<S>(), out, begin, end);
    }
  });
  if (need_rest && shared_rest) {
    grad_rest = at::zeros(rest.sizes(), rest.options());
    for (int64_t task = 0; task < tasks; ++task) {
      if (!buffers[task].defined()) continue;
      const int64_t first_sequence = task_begin(task) / frames;
      grad_rest.narrow(0, first_sequence, buffers[task].size(0)).select(1, 0).add_(buffers[task]);
    }
  }
  return {grad_rest, grad_transforms, grad_translation};
}

class SkinFunction : public torch::autograd::Function<SkinFunction> {
 public:
  static at::Tensor forward(torch::autograd::AutogradContext* ctx, const at::Tensor& rest,
                            const at::Tensor& transforms, const at::Tensor& translation, const at::Tensor& offsets,
                            const at::Tensor& joints, const at::Tensor& weights) {
    ctx->save_for_backward({rest, transforms, offsets, joints, weights});
    return rest.scalar_type() == at::kDouble ? Forward<double>(rest, transforms, translation, offsets, joints, weights)
                                             : Forward<float>(rest, transforms, translation, offsets, joints, weights);
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grad_outputs) {
    const auto saved = ctx->get_saved_variables();
    const at::Tensor& rest = saved[0];
    if (!grad_outputs[0].defined()) return {at::Tensor(), at::Tensor(), at::Tensor(), at::Tensor(), at::Tensor(), at::Tensor()};
    const at::Tensor grad = grad_outputs[0].to(rest.scalar_type()).contiguous();
    const bool need_rest = ctx->needs_input_grad(0), need_transforms = ctx->needs_input_grad(1),
               need_translation = ctx->needs_input_grad(2);
    std::vector<at::Tensor> grads =
        rest.scalar_type() == at::kDouble
            ? Backward<double>(grad, rest, saved[1], saved[2], saved[3], saved[4], need_rest, need_transforms,
                               need_translation)
            : Backward<float>(grad, rest, saved[1], saved[2], saved[3], saved[4], need_rest, need_transforms,
                              need_translation);
    return {grads[0], grads[1], grads[2], at::Tensor(), at::Tensor(), at::Tensor()};
  }
};

template <typename S>
SparseSkinningWeights SparseFromDense(const at::Tensor& dense) {
  const int64_t nv = dense.size(0), nj = dense.size(1);
  const S* w = dense.data_ptr<S>();
  std::vector<int32_t> offsets(nv + 1, 0), joints;
  std::vector<S> weights;
  for (int64_t v = 0; v < nv; ++v) {
    for (int64_t j = 0; j < nj; ++j) {
      if (w[v * nj + j] != S(0)) {
        joints.push_back(static_cast<int32_t>(j));
        weights.push_back(w[v * nj + j]);
      }
    }
    TORCH_CHECK_VALUE(joints.size() < static_cast<size_t>(INT32_MAX), "too many skinning weights");
    offsets[v + 1] = static_cast<int32_t>(joints.size());
  }
  SparseSkinningWeights out;
  out.num_joints = nj;
  out.offsets = at::tensor(offsets, at::kInt);
  out.joints = at::tensor(joints, at::kInt).reshape({static_cast<int64_t>(joints.size())});
  out.weights = at::tensor(weights, dense.options()).reshape({static_cast<int64_t>(weights.size())});
  return out;
}

}  // namespace

const char* SkinningKernelIsa() { return UseAvx2() ? "avx2+fma" : "baseline"; }

void ForceBaselineSkinningKernel(bool force) { force_baseline.store(force, std::memory_order_relaxed); }

SparseSkinningWeights SparseSkinningWeights::FromDense(const at::Tensor& dense) {
  TORCH_CHECK_VALUE(dense.dim() == 2, "skinning weights: expected [V, J], got ", dense.sizes());
  TORCH_CHECK_VALUE(dense.scalar_type() == at::kFloat || dense.scalar_type() == at::kDouble,
                    "skinning weights: expected float32 or float64");
  TORCH_CHECK_VALUE(dense.size(0) < INT32_MAX && dense.size(1) < INT32_MAX, "skinning weights: too large");
  const at::Tensor c = dense.cpu().contiguous();
  return c.scalar_type() == at::kDouble ? SparseFromDense<double>(c) : SparseFromDense<float>(c);
}

int64_t SparseSkinningWeights::max_influences() const {
  if (!defined() || offsets.size(0) < 2) return 0;
  return (offsets.narrow(0, 1, offsets.size(0) - 1) - offsets.narrow(0, 0, offsets.size(0) - 1)).max().item<int64_t>();
}

at::Tensor SkinVertices(const at::Tensor& rest_vertices, const at::Tensor& transforms, const at::Tensor& translation,
                        const SparseSkinningWeights& weights) {
  TORCH_CHECK_VALUE(weights.defined(), "SkinVertices: sparse weights are not set");
  TORCH_CHECK_VALUE(transforms.dim() == 5 && transforms.size(3) == 3 && transforms.size(4) == 4,
                    "SkinVertices: transforms must be [B, T, J, 3, 4], got ", transforms.sizes());
  const int64_t batch = transforms.size(0), frames = transforms.size(1);
  TORCH_CHECK_VALUE(transforms.size(2) == weights.num_joints, "SkinVertices: transforms have ", transforms.size(2),
                    " joints, the weights ", weights.num_joints);
  TORCH_CHECK_VALUE(rest_vertices.dim() == 4 && rest_vertices.size(0) == batch &&
                        (rest_vertices.size(1) == 1 || rest_vertices.size(1) == frames) &&
                        rest_vertices.size(2) == weights.num_vertices() && rest_vertices.size(3) == 3,
                    "SkinVertices: rest_vertices must be [", batch, ", 1 or ", frames, ", ",
                    weights.num_vertices(), ", 3], got ", rest_vertices.sizes());
  TORCH_CHECK_VALUE(translation.dim() == 3 && translation.size(0) == batch && translation.size(1) == frames &&
                        translation.size(2) == 3,
                    "SkinVertices: translation must be [", batch, ", ", frames, ", 3], got ", translation.sizes());
  const at::ScalarType dtype = transforms.scalar_type();
  TORCH_CHECK_VALUE(dtype == at::kFloat || dtype == at::kDouble, "SkinVertices: expected float32 or float64");
  TORCH_CHECK_VALUE(rest_vertices.scalar_type() == dtype && translation.scalar_type() == dtype &&
                        weights.weights.scalar_type() == dtype,
                    "SkinVertices: rest_vertices, transforms, translation and weights must share one dtype");
  TORCH_CHECK_VALUE(rest_vertices.device().is_cpu() && transforms.device().is_cpu() && translation.device().is_cpu(),
                    "SkinVertices: CPU tensors only");
  return SkinFunction::apply(rest_vertices.contiguous(), transforms.contiguous(), translation.contiguous(),
                             weights.offsets, weights.joints, weights.weights);
}

}  // namespace motionprior::body
