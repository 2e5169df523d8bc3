#include "core/body/body_model.h"

#include "absl/strings/string_view.h"
#include <ATen/ATen.h>

#include <cstring>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/body/lbs.h"
#include "core/body/smpl_skeleton.h"
#include "core/geometry/kinematics.h"
#include "core/io/npy_tensor.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::body {
namespace {

// Skinning weight rows may deviate from 1 by this much (files store float32).
constexpr double kWeightSumTolerance = 1e-3;

std::string Where(const std::string& name, absl::string_view key) { return absl::StrCat(name, ":", key); }

absl::Status ShapeError(const std::string& name, absl::string_view key, absl::string_view expected,
                        const at::Tensor& got) {
  std::string shape = "(";
  for (int64_t d = 0; d < got.dim(); ++d) absl::StrAppend(&shape, d ? ", " : "", got.size(d));
  absl::StrAppend(&shape, ")");
  return absl::InvalidArgumentError(absl::StrCat(Where(name, key), ": expected shape ", expected, ", got ", shape));
}

absl::StatusOr<at::Tensor> IntegerArray(const io::NpzArchive& archive, absl::string_view key) {
  MP_ASSIGN_OR_RETURN(const io::NpyArray* array, archive.Get(key));
  const std::string what = Where(archive.source, key);
  MP_ASSIGN_OR_RETURN(at::Tensor tensor, io::NpyToTensor(*array, what));
  if (at::isFloatingType(tensor.scalar_type())) {
    // Some converters store integer tables as floats; accept exact integers.
    if (!at::isfinite(tensor).all().item<bool>() || !(tensor == tensor.round()).all().item<bool>()) {
      return absl::InvalidArgumentError(absl::StrCat(what, ": expected integer values"));
    }
  } else if (tensor.scalar_type() == at::kBool) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": expected an integer array, got bool"));
  }
  return tensor.to(at::kLong);
}

// Hash of the arrays' bytes (FNV-1a, 64 bit), as 16 hex digits.
std::string Fingerprint(const BodyModelData& data) {
  uint64_t hash = 1469598103934665603ull;
  auto mix = [&hash](const at::Tensor& t) {
    if (!t.defined()) return;
    const at::Tensor c = t.contiguous();
    const auto* bytes = static_cast<const uint8_t*>(c.data_ptr());
    const size_t n = c.numel() * c.element_size();
    for (size_t i = 0; i < n; ++i) hash = (hash ^ bytes[i]) * 1099511628211ull;
    hash = (hash ^ static_cast<uint64_t>(n)) * 1099511628211ull;
  };
  mix(data.v_template);
  mix(data.shapedirs);
  mix(data.posedirs);
  mix(data.j_regressor);
  mix(data.weights);
  mix(data.faces);
  mix(at::tensor(data.parents, at::kLong));
  return absl::StrFormat("%016x", hash);
}

absl::Status ValidateData(const BodyModelData& data, const std::string& name) {
  if (!data.v_template.defined() || data.v_template.dim() != 2 || data.v_template.size(1) != 3 ||
      data.v_template.size(0) == 0) {
    return data.v_template.defined() ? ShapeError(name, "v_template", "(V, 3) with V > 0", data.v_template)
                                     : absl::InvalidArgumentError(Where(name, "v_template") + ": missing");
  }
  const int64_t v = data.v_template.size(0);
  const int64_t j = static_cast<int64_t>(data.parents.size());
  if (absl::Status s = geometry::ValidateParents(data.parents); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(Where(name, "kintree_table"), ": ", s.message()));
  }
  if (!data.shapedirs.defined() || data.shapedirs.dim() != 3 || data.shapedirs.size(0) != v ||
      data.shapedirs.size(1) != 3) {
    return ShapeError(name, "shapedirs", absl::StrCat("(", v, ", 3, S)"), data.shapedirs);
  }
  if (data.posedirs.defined() && (data.posedirs.dim() != 3 || data.posedirs.size(0) != v ||
                                  data.posedirs.size(1) != 3 || data.posedirs.size(2) != 9 * (j - 1))) {
    return ShapeError(name, "posedirs", absl::StrCat("(", v, ", 3, ", 9 * (j - 1), ")"), data.posedirs);
  }
  if (!data.j_regressor.defined() || data.j_regressor.dim() != 2 || data.j_regressor.size(0) != j ||
      data.j_regressor.size(1) != v) {
    return ShapeError(name, "J_regressor", absl::StrCat("(", j, ", ", v, ")"), data.j_regressor);
  }
  if (!data.weights.defined() || data.weights.dim() != 2 || data.weights.size(0) != v || data.weights.size(1) != j) {
    return ShapeError(name, "weights", absl::StrCat("(", v, ", ", j, ")"), data.weights);
  }
  const at::Tensor row_error = (data.weights.sum(1) - 1.0).abs();
  if (row_error.max().item<double>() > kWeightSumTolerance) {
    const int64_t bad = row_error.argmax().item<int64_t>();
    return absl::InvalidArgumentError(absl::StrFormat("%s: skinning weights of vertex %d sum to %.6f, expected 1",
                                                      Where(name, "weights"), bad,
                                                      data.weights[bad].sum().item<double>()));
  }
  if (!data.faces.defined() || data.faces.dim() != 2 || data.faces.size(1) != 3) {
    return data.faces.defined() ? ShapeError(name, "f", "(F, 3)", data.faces)
                                : absl::InvalidArgumentError(Where(name, "f") + ": missing");
  }
  if (data.faces.numel() > 0 && (data.faces.min().item<int64_t>() < 0 || data.faces.max().item<int64_t>() >= v)) {
    return absl::InvalidArgumentError(
        absl::StrCat(Where(name, "f"), ": face vertex indices must lie in [0, ", v, ")"));
  }
  for (const auto* t : {&data.v_template, &data.shapedirs, &data.j_regressor, &data.weights}) {
    if (!at::isfinite(*t).all().item<bool>()) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": model arrays contain NaN or infinite values"));
    }
  }
  return absl::OkStatus();
}

BodyModelData ToDType(const BodyModelData& data, at::ScalarType dtype) {
  BodyModelData out = data;
  out.v_template = data.v_template.to(dtype);
  out.shapedirs = data.shapedirs.to(dtype);
  if (data.posedirs.defined()) out.posedirs = data.posedirs.to(dtype);
  out.j_regressor = data.j_regressor.to(dtype);
  out.weights = data.weights.to(dtype);
  return out;
}

}  // namespace

absl::StatusOr<BodyModel> BodyModel::Load(const std::string& path) {
  MP_ASSIGN_OR_RETURN(io::NpzArchive archive, io::ReadNpz(path));
  return FromArchive(archive);
}

absl::StatusOr<BodyModel> BodyModel::FromArchive(const io::NpzArchive& archive) {
  return CatchTorchErrors(archive.source, [&]() -> absl::StatusOr<BodyModel> {
    const std::string& name = archive.source;
    BodyModelData data;
    auto floats = [&](absl::string_view key, std::vector<int64_t> shape) -> absl::StatusOr<at::Tensor> {
      MP_ASSIGN_OR_RETURN(const io::NpyArray* array, archive.Get(key));
      return io::NpyToFloat64(*array, Where(name, key), shape);
    };
    MP_ASSIGN_OR_RETURN(data.v_template, floats("v_template", {-1, 3}));
    const int64_t v = data.v_template.size(0);

    MP_ASSIGN_OR_RETURN(at::Tensor kintree, IntegerArray(archive, "kintree_table"));
    if (kintree.dim() != 2 || kintree.size(0) != 2) return ShapeError(name, "kintree_table", "(2, J)", kintree);
    const int64_t j = kintree.size(1);
    for (int64_t i = 0; i < j; ++i) {
      const int64_t parent = kintree[0][i].item<int64_t>();
      // The root's parent is stored as -1 or as 2^32-1 (uint32 of -1).
      data.parents.push_back(parent < 0 || parent >= j ? -1 : parent);
    }
    // kintree_table's second row holds joint ids; SMPL files store 0..J-1.
    if (!(kintree[1] == at::arange(j, at::kLong)).all().item<bool>()) {
      return absl::InvalidArgumentError(
          absl::StrCat(Where(name, "kintree_table"), ": second row must list joints 0..", j - 1, " in order"));
    }

    MP_ASSIGN_OR_RETURN(data.shapedirs, floats("shapedirs", {v, 3, -1}));
    if (const io::NpyArray* posedirs = archive.Find("posedirs"); posedirs != nullptr) {
      MP_ASSIGN_OR_RETURN(data.posedirs, io::NpyToFloat64(*posedirs, Where(name, "posedirs"), {v, 3, 9 * (j - 1)}));
      // An all-zero corrective (as in motionprior's own model) costs time and
      // changes nothing.
      if (data.posedirs.abs().max().item<double>() == 0.0) data.posedirs = at::Tensor();
    }
    MP_ASSIGN_OR_RETURN(data.j_regressor, floats("J_regressor", {j, v}));
    MP_ASSIGN_OR_RETURN(data.weights, floats("weights", {v, j}));
    MP_ASSIGN_OR_RETURN(data.faces, IntegerArray(archive, "f"));
    return Create(std::move(data), name);
  });
}

absl::StatusOr<BodyModel> BodyModel::Create(BodyModelData data, std::string name) {
  return CatchTorchErrors(name, [&]() -> absl::StatusOr<BodyModel> {
    data.v_template = data.v_template.defined() ? data.v_template.to(at::kDouble).contiguous() : data.v_template;
    for (at::Tensor* t : {&data.shapedirs, &data.posedirs, &data.j_regressor, &data.weights}) {
      if (t->defined()) *t = t->to(at::kDouble).contiguous();
    }
    if (data.faces.defined()) data.faces = data.faces.to(at::kLong).contiguous();
    MP_RETURN_IF_ERROR(ValidateData(data, name));
    BodyModel model;
    model.num_body_joints_ = static_cast<int64_t>(data.parents.size()) == kSmplHNumJoints
                                 ? kSmplNumBodyJoints
                                 : static_cast<int64_t>(data.parents.size());
    model.fingerprint_ = Fingerprint(data);
    model.data_float_ = ToDType(data, at::kFloat);
    model.sparse_weights_ = SparseSkinningWeights::FromDense(data.weights);
    model.sparse_weights_float_ = SparseSkinningWeights::FromDense(model.data_float_.weights);
    model.data_ = std::move(data);
    model.name_ = std::move(name);
    return model;
  });
}

absl::Status BodyModel::Save(const std::string& path) const {
  return CatchTorchErrors(path, [&]() -> absl::Status {
    std::map<std::string, io::NpyArray> arrays;
    arrays["v_template"] = io::TensorToNpy(data_.v_template);
    arrays["shapedirs"] = io::TensorToNpy(data_.shapedirs);
    arrays["posedirs"] = io::TensorToNpy(data_.posedirs.defined()
                                             ? data_.posedirs
                                             : at::zeros({num_vertices(), 3, 9 * (num_joints() - 1)}, at::kDouble));
    arrays["J_regressor"] = io::TensorToNpy(data_.j_regressor);
    arrays["weights"] = io::TensorToNpy(data_.weights);
    arrays["f"] = io::TensorToNpy(data_.faces.to(at::kInt));
    std::vector<int64_t> kintree;
    for (int64_t p : data_.parents) kintree.push_back(p);
    for (int64_t i = 0; i < num_joints(); ++i) kintree.push_back(i);
    arrays["kintree_table"] = io::NpyArray::FromInt64({2, num_joints()}, kintree.data());
    return io::WriteNpz(path, arrays);
  });
}

const BodyModelData& BodyModel::DataFor(at::ScalarType dtype) const {
  return dtype == at::kDouble ? data_ : data_float_;
}

const SparseSkinningWeights& BodyModel::SparseWeightsFor(at::ScalarType dtype) const {
  return dtype == at::kDouble ? sparse_weights_ : sparse_weights_float_;
}

at::Tensor BodyModel::ShapedVertices(const at::Tensor& betas) const {
  const BodyModelData& d = DataFor(betas.scalar_type());
  const int64_t s = betas.size(-1);
  TORCH_CHECK_VALUE(s <= num_betas(), "betas has ", s, " coefficients, the model has ", num_betas());
  if (s == 0) {
    std::vector<int64_t> shape(betas.sizes().begin(), betas.sizes().end() - 1);
    shape.insert(shape.end(), {num_vertices(), 3});
    return d.v_template.expand(shape);
  }
  // [..., s] x [s, V*3] -> [..., V*3]: one matrix product, not V small ones.
  const at::Tensor dirs = d.shapedirs.narrow(2, 0, s).reshape({num_vertices() * 3, s});
  std::vector<int64_t> shape(betas.sizes().begin(), betas.sizes().end() - 1);
  shape.insert(shape.end(), {num_vertices(), 3});
  return d.v_template + at::matmul(betas, dirs.t()).view(shape);
}

at::Tensor BodyModel::RestJoints(const at::Tensor& shaped_vertices) const {
  return at::matmul(DataFor(shaped_vertices.scalar_type()).j_regressor, shaped_vertices);
}

PosedBody BodyModel::Forward(const at::Tensor& betas, const at::Tensor& local_rotations, const at::Tensor& translation,
                             const PoseOptions& options) const {
  const at::ScalarType dtype = local_rotations.scalar_type();
  const BodyModelData& d = DataFor(dtype);
  const int64_t batch = local_rotations.size(0), frames = local_rotations.size(1);
  at::Tensor rotations = local_rotations;
  if (rotations.size(2) < num_joints()) {
    // Joints the caller did not pose (e.g. SMPL-H hands) stay at rest.
    const at::Tensor rest = at::eye(3, rotations.options())
                                .expand({batch, frames, num_joints() - rotations.size(2), 3, 3});
    rotations = at::cat({rotations, rest}, 2);
  }
  SkinningInputs inputs;
  inputs.shaped_vertices = ShapedVertices(betas.to(dtype));
  inputs.rest_joints = RestJoints(inputs.shaped_vertices);
  inputs.local_rotations = rotations;
  inputs.translation = translation.to(dtype);
  inputs.weights = d.weights;
  inputs.sparse_weights = SparseWeightsFor(dtype);
  if (d.posedirs.defined() && options.compute_vertices) {
    const at::Tensor eye = at::eye(3, rotations.options());
    const at::Tensor features = (rotations.narrow(2, 1, num_joints() - 1) - eye).flatten(2);  // [B, T, 9(J-1)]
    const at::Tensor dirs = d.posedirs.reshape({num_vertices() * 3, 9 * (num_joints() - 1)});
    inputs.pose_offsets = at::matmul(features, dirs.t()).view({batch, frames, num_vertices(), 3});
  }
  const SkinnedBody skinned = options.reference_skinning
                                  ? LinearBlendSkinningReference(inputs, d.parents, options.compute_vertices)
                                  : LinearBlendSkinning(inputs, d.parents, options.compute_vertices);
  return {skinned.vertices, skinned.joints};
}

absl::Status BodyModel::CheckPoseArguments(const at::Tensor& betas, const at::Tensor& local_rotations,
                                           const at::Tensor& translation) const {
  if (!local_rotations.defined() || local_rotations.dim() != 5 || local_rotations.size(3) != 3 ||
      local_rotations.size(4) != 3 ||
      (local_rotations.size(2) != num_joints() && local_rotations.size(2) != num_body_joints())) {
    return absl::InvalidArgumentError(absl::StrCat("local_rotations: expected [B, T, ", num_joints(), " or ",
                                                   num_body_joints(), ", 3, 3], got ",
                                                   local_rotations.defined() ? c10::str(local_rotations.sizes())
                                                                             : std::string("nothing")));
  }
  if (local_rotations.scalar_type() != at::kFloat && local_rotations.scalar_type() != at::kDouble) {
    return absl::InvalidArgumentError("local_rotations: expected float32 or float64");
  }
  const int64_t batch = local_rotations.size(0), frames = local_rotations.size(1);
  if (!betas.defined() || betas.dim() != 2 || betas.size(0) != batch || betas.size(1) > num_betas()) {
    return absl::InvalidArgumentError(absl::StrCat("betas: expected [", batch, ", S] with S <= ", num_betas(),
                                                   ", got ", betas.defined() ? c10::str(betas.sizes()) : "nothing"));
  }
  if (!translation.defined() || translation.dim() != 3 || translation.size(0) != batch ||
      translation.size(1) != frames || translation.size(2) != 3) {
    return absl::InvalidArgumentError(absl::StrCat("translation: expected [", batch, ", ", frames, ", 3], got ",
                                                   translation.defined() ? c10::str(translation.sizes()) : "nothing"));
  }
  for (const auto& [tensor, field] : {std::pair{&betas, "betas"}, std::pair{&local_rotations, "local_rotations"},
                                      std::pair{&translation, "translation"}}) {
    if (tensor->numel() > 0 && !at::isfinite(*tensor).all().item<bool>()) {
      return absl::InvalidArgumentError(absl::StrCat(field, ": contains NaN or infinite values"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<PosedBody> BodyModel::Pose(const at::Tensor& betas, const at::Tensor& local_rotations,
                                          const at::Tensor& translation, const PoseOptions& options) const {
  return CatchTorchErrors(absl::StrCat(name_, ": pose"), [&]() -> absl::StatusOr<PosedBody> {
    MP_RETURN_IF_ERROR(CheckPoseArguments(betas, local_rotations, translation));
    return Forward(betas, local_rotations, translation, options);
  });
}

}  // namespace motionprior::body
