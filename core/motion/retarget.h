// File: retarget.h
//
// Retargeting a SkeletonMotion (any rig) onto the SMPL 24-joint tree of any
// SMPL-family BodyModel, with a JointMap (joint_map.h), giving a BodyMotion.
//
// Method (per frame, all in the target's axes: Y up, metres):
// 1. Forward kinematics of the source from its root, so extra root joints,
//    zero-length joints and bone-local offsets need no special cases.
// 2. A reference pose of the source: every local rotation zero except the
//    joints above the mapped pelvis (their frame-0 rotations, e.g. a constant
//    Z-up-to-Y-up root). For each mapped SMPL joint k with a mapped child c
//    along its chain, a constant calibration Q_k turns the SMPL rest bone
//    t_kc (T-pose) onto the source's reference bone: the shortest rotation,
//    or for a bone pointing the opposite way (bone-local rigs), a half turn
//    about the map's flip_axis first. Q_k carries the source frame's twist.
//    With the map's tpose_frame, Q_k is instead the inverse of the source
//    joint's world rotation in that frame (the performer in the T-pose),
//    which fixes twist and leaf joints for rigs of any joint-frame convention.
// The file's unit: the map's, else the file's, else InferMetresPerUnit.
// 3. Per frame, R_k = Swing(R0 t_kc -> s_kc) * R0 with R0 = G_k * Q_k (G_k the
//    source joint's world rotation): bone directions match the source
//    exactly, twist follows the source. The pelvis keeps the source root's
//    orientation (calibrated at the reference pose with the hip line and the
//    spine), turned so the hip line (left minus right hip) matches exactly.
//    SMPL joints the map leaves out stay at rest under their parent.
// 4. beta: fitted (ridge least squares, a few Gauss-Newton steps) so the
//    model's rest bone lengths match the source's mean bone lengths. gamma
//    places the model's hip centre at s * the source's hip centre (rigs put
//    their root at different heights), s = model leg length / source leg
//    length, so feet keep their stride.
// 5. The floor (RetargetOptions::place_on_floor): the whole motion moved up
//    or down so the feet's skin touches y = 0 in the frames the source's
//    feet are on the ground (foot_contacts.h): captures put their floors
//    anywhere.
// The head, a leaf of SMPL's tree, keeps its parent's calibrated frame.
// Quality: for every mapped bone, the angle between its direction in the
// source and in the retargeted motion (target FK of the float32 result).
// "Structural" offsets, rigid inside the SMPL pelvis or chest (pelvis->hips,
// pelvis->spine1 when the pelvis is solved from the hips, spine3->collars),
// cannot all match a rig of other proportions; they measure the two rigs'
// differences and are reported apart.
#ifndef MOTIONPRIOR_CORE_MOTION_RETARGET_H_
#define MOTIONPRIOR_CORE_MOTION_RETARGET_H_

#include <array>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/motion/body_motion.h"
#include "core/motion/joint_map.h"
#include "core/motion/skeleton_motion.h"

namespace motionprior::motion {

// The parts of a body model that retargeting needs, extracted once (cheap to
// reuse across thousands of clips).
struct RetargetTarget {
  std::string model_name;
  std::array<Eigen::Vector3d, body::kSmplNumJoints> rest_joints;  // At beta = 0.
  // d rest_joints / d beta, per joint [3, S].
  std::array<Eigen::MatrixXd, body::kSmplNumJoints> joint_shape_dirs;
  int64_t num_betas = 0;
  bool has_hands = true;  // Joints 22/23 are SMPL hands (false for SMPL-H).
  // Each foot's skin (left, right): the vertices at beta = 0 whose heaviest
  // skinning weight is on the ankle or the toes, relative to the ankle's rest
  // position (the result's toes never turn against the ankle: they are not
  // modelled). Where the sole is, for placing the floor.
  std::array<std::vector<Eigen::Vector3d>, 2> foot_skin;

  static absl::StatusOr<RetargetTarget> FromBodyModel(const body::BodyModel& model);
  std::array<Eigen::Vector3d, body::kSmplNumJoints> RestJoints(const Eigen::VectorXd& betas) const;
};

struct RetargetOptions {
  // Shape coefficients in the result (at most the model's); METHOD.md uses 8.
  int num_betas = 8;
  // Fit beta to the source bone lengths; false keeps beta = 0.
  bool fit_betas = true;
  // Ridge weight on |beta|^2 (metres^2 per unit beta^2) in the fit.
  double beta_regularization = 1e-4;
  // |beta_i| is clamped to this after the fit.
  double max_abs_beta = 4.0;
  // Overrides the file's frame rate when > 0 (the manifest's true fps).
  double fps = 0.0;
  // Frames to drop at the start; -1 uses the joint map's trim_start_frames.
  int64_t trim_start_frames = -1;
  // Scale the root displacement by the leg-length ratio (else 1).
  bool scale_translation_by_legs = true;
  // Put the floor at y = 0: the result moved up or down so that its soles,
  // in the frames the source's feet are on the ground (foot_contacts.h),
  // touch y = 0 (the 10th percentile of their lowest points). A capture's
  // floor lies wherever its calibration put it: on the shipped data the
  // scaled source put the soles -150 to +95 mm from y = 0 (10th-90th
  // percentile of clips of one rig; docs/motion_data.md). Clips with no
  // mapped foot or no contact keep the source's heights. false: always keep.
  bool place_on_floor = true;

  absl::Status Validate() const;
};

struct BoneError {
  std::string name;  // "left_knee->left_ankle"
  bool structural = false;
  int64_t count = 0;
  double sum_degrees = 0.0;
  double max_degrees = 0.0;
  double mean() const { return count > 0 ? sum_degrees / count : 0.0; }
  void Merge(const BoneError& other);
};

struct RetargetSummary {
  std::string source;
  std::string rig;
  int64_t frames = 0;
  double fps = 0.0;
  double metres_per_unit = 0.0;
  // Where metres_per_unit came from: "joint map", "file", or "inferred from
  // the legs (N units)" when neither gives it (InferMetresPerUnit).
  std::string unit_source;
  double translation_scale = 1.0;
  double source_leg_length = 0.0;  // metres
  double target_leg_length = 0.0;  // metres
  double bone_length_rms = 0.0;    // metres, after the beta fit
  double floor_shift = 0.0;        // metres the result was moved up (RetargetOptions::place_on_floor)
  std::vector<double> betas;
  std::vector<BoneError> bones;
  // What a user should look at before trusting the clip: an implausible leg
  // length (a wrong unit or a wrong hip/knee/ankle in the map), left and
  // right legs or arms swapped in the map.
  std::vector<std::string> warnings;
  // Over the non-structural bones: mean of all angles, and the largest.
  double MeanDegrees() const;
  double MaxDegrees() const;
  // Mapped bones of zero length in the source in every frame (two SMPL joints
  // on one source joint): their directions could not be checked, and the
  // mean and maximum above leave them out.
  std::vector<std::string> UncheckedBones() const;
  std::string BriefReport() const;
};

// The source as the retargeting saw it, for judging the result against it
// (retarget_quality.h): every frame of the mapped joints in the target's
// axes and metres, before the displacement scale.
struct RetargetTrace {
  std::vector<std::array<Eigen::Vector3d, body::kSmplNumJoints>> positions;  // [frames]
  std::vector<std::array<Eigen::Matrix3d, body::kSmplNumJoints>> rotations;  // [frames], world
  // Every joint of the file, for drawing it: the tree (SkeletonMotion's),
  // each SMPL joint's source joint (-1: unmapped) and the positions [frames][J].
  std::vector<int64_t> source_parents;
  std::array<int64_t, body::kSmplNumJoints> source_of{};
  bool mapped(int64_t smpl_joint) const { return source_of[smpl_joint] >= 0; }
  std::vector<std::vector<Eigen::Vector3d>> source_joints;
  double fps = 0.0;
  double translation_scale = 1.0;
};

// A person's legs (hip -> knee -> ankle) measure 0.4-1.3 m: outside that the
// unit or the map is wrong.
inline constexpr double kMinPlausibleLegMetres = 0.4;
inline constexpr double kMaxPlausibleLegMetres = 1.3;

// The file unit, from a leg that measures `leg_units` in it, among metres,
// centimetres, millimetres, inches and feet: the one unit that makes it a
// plausible leg. INVALID_ARGUMENT, asking for the joint map's
// "units_to_metres", when none does or two do (45 units: centimetres or
// inches). `source` names the file in the error.
absl::StatusOr<double> InferMetresPerUnit(double leg_units, const std::string& source);

// Retargets `source` with `map` onto `target`. Errors name the source file,
// the map file and the joint (e.g. a map naming a joint the file lacks).
// `summary` and `trace`, when given, are filled.
absl::StatusOr<BodyMotion> Retarget(const SkeletonMotion& source, const JointMap& map, const RetargetTarget& target,
                                    const RetargetOptions& options, RetargetSummary* summary = nullptr,
                                    RetargetTrace* trace = nullptr);

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_RETARGET_H_
