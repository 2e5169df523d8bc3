// File: value_ranges.h
//
// The magnitudes the model accepts, shared by the runtime (Sample's options)
// and the service's conversion of requests (server/convert.cc). Finite is not
// enough: past these the network's float32 arithmetic overflows (6D rotations
// x 1e30, betas or translations of 3e38, a duration of 1e-300 s all gave
// all-NaN answers; issue 18), and each is far outside anything a real motion
// holds. Torch-free, so the proto layer may include it.
#ifndef MOTIONPRIOR_CORE_MODEL_VALUE_RANGES_H_
#define MOTIONPRIOR_CORE_MODEL_VALUE_RANGES_H_

namespace motionprior::model {

// Rotation parameters are O(1) (axis-angle a few pi).
inline constexpr double kMaxAbsRotationValue = 1e3;
// Positions and origins, metres.
inline constexpr double kMaxAbsPositionM = 1e5;
// Shape coefficients: standard deviations of the body model's shape space.
inline constexpr double kMaxAbsBeta = 10.0;
// The prior's latents stay within a few units of 0.
inline constexpr double kMaxAbsLatent = 1e4;
inline constexpr double kMaxAbsHeadingRad = 1e4;
inline constexpr double kMaxAbsStartTimeS = 1e9;
// Shortest motion or clip, seconds.
inline constexpr double kMinDurationS = 1e-3;
// Sample's temperature scales standard deviations: 10 is already noise.
inline constexpr double kMaxTemperature = 10.0;
inline constexpr double kMaxSampleSeconds = 1e6;

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_VALUE_RANGES_H_
