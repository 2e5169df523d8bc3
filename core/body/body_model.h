// File: body_model.h
//
// An SMPL-family body model M(theta, gamma, beta): mesh template, shape space,
// optional pose correctives, joint regressor, skinning weights and kinematic
// tree, loaded from the standard SMPL .npz layout:
//
//   v_template [V, 3]     shapedirs [V, 3, S]    posedirs [V, 3, 9(J-1)] (optional)
//   J_regressor [J, V]    weights [V, J]         kintree_table [2, J]    f [F, 3]
//
// float32 or float64, C or Fortran order. J = 24 (SMPL) or 52 (SMPL-H, as AMASS
// uses; its first 22 joints are the body joints). Units are metres, Y up.
//
//   MP_ASSIGN_OR_RETURN(BodyModel model, BodyModel::Load("models/body.npz"));
//   MP_ASSIGN_OR_RETURN(PosedBody body, model.Pose(betas, rotations, translation));
#ifndef MOTIONPRIOR_CORE_BODY_BODY_MODEL_H_
#define MOTIONPRIOR_CORE_BODY_BODY_MODEL_H_

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/lbs_kernel.h"
#include "core/io/npz.h"

namespace motionprior::body {

// The arrays of a body model, float64 on the CPU.
struct BodyModelData {
  at::Tensor v_template;   // [V, 3]
  at::Tensor shapedirs;    // [V, 3, S]; S may be 0.
  at::Tensor posedirs;     // [V, 3, 9(J-1)], or undefined.
  at::Tensor j_regressor;  // [J, V]
  at::Tensor weights;      // [V, J]
  at::Tensor faces;        // [F, 3] int64, triangle vertex indices.
  std::vector<int64_t> parents;  // [J], parents[0] = -1.
};

struct PosedBody {
  at::Tensor vertices;  // [B, T, V, 3] (undefined when not requested).
  at::Tensor joints;    // [B, T, J, 3], all J joints of the model.
};

struct PoseOptions {
  // Skin the mesh; false computes the joints only (much cheaper).
  bool compute_vertices = true;
  // Skin with the dense reference implementation (LinearBlendSkinningReference)
  // instead of the sparse kernel: same result to round-off, several times
  // slower. For tests and benchmarks.
  bool reference_skinning = false;
};

class BodyModel {
 public:
  // Loads a model from an .npz file. Errors name the file, the key and what
  // was expected.
  static absl::StatusOr<BodyModel> Load(const std::string& path);
  // Reads a model from an archive already in memory.
  static absl::StatusOr<BodyModel> FromArchive(const io::NpzArchive& archive);
  // Validates `data` and builds a model; `name` identifies it in messages.
  static absl::StatusOr<BodyModel> Create(BodyModelData data, std::string name);

  // Writes the model in the SMPL .npz layout (float64), readable by Load and
  // by NumPy.
  absl::Status Save(const std::string& path) const;

  const BodyModelData& data() const { return data_; }
  const std::string& name() const { return name_; }
  // A hash of the model's arrays: two models with the same fingerprint give the
  // same bodies. Checkpoints record it.
  const std::string& fingerprint() const { return fingerprint_; }
  int64_t num_vertices() const { return data_.v_template.size(0); }
  int64_t num_joints() const { return static_cast<int64_t>(data_.parents.size()); }
  // 22 for SMPL-H (its hand joints are not body joints); otherwise all joints.
  int64_t num_body_joints() const { return num_body_joints_; }
  int64_t num_betas() const { return data_.shapedirs.size(2); }
  bool has_posedirs() const { return data_.posedirs.defined(); }

  // Rest-pose vertices [..., V, 3] and joints [..., J, 3] for betas [..., S']
  // (S' <= num_betas(); missing coefficients count as 0). Throws c10::Error on
  // bad shapes; use Pose() at API edges.
  at::Tensor ShapedVertices(const at::Tensor& betas) const;
  at::Tensor RestJoints(const at::Tensor& shaped_vertices) const;

  // Poses the model. betas [B, S'] with S' <= num_betas(); local_rotations
  // [B, T, J', 3, 3] with J' = num_joints() or num_body_joints() (missing joints
  // stay at rest); translation [B, T, 3] in metres. The output dtype follows
  // local_rotations (float or double). Throws c10::Error on bad shapes.
  PosedBody Forward(const at::Tensor& betas, const at::Tensor& local_rotations, const at::Tensor& translation,
                    const PoseOptions& options = {}) const;

  // Forward with every argument checked first (shapes, dtypes, finiteness);
  // never throws.
  absl::StatusOr<PosedBody> Pose(const at::Tensor& betas, const at::Tensor& local_rotations,
                                 const at::Tensor& translation, const PoseOptions& options = {}) const;

 private:
  BodyModel() = default;
  absl::Status CheckPoseArguments(const at::Tensor& betas, const at::Tensor& local_rotations,
                                  const at::Tensor& translation) const;
  // The model's arrays in the dtype of a call (float32 copies are cached).
  const BodyModelData& DataFor(at::ScalarType dtype) const;
  const SparseSkinningWeights& SparseWeightsFor(at::ScalarType dtype) const;

  BodyModelData data_;
  BodyModelData data_float_;
  // data_.weights and data_float_.weights in sparse form, built once.
  SparseSkinningWeights sparse_weights_;
  SparseSkinningWeights sparse_weights_float_;
  std::string name_;
  std::string fingerprint_;
  int64_t num_body_joints_ = 0;
};

}  // namespace motionprior::body

#endif  // MOTIONPRIOR_CORE_BODY_BODY_MODEL_H_
