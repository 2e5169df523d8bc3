// File: vertical_turn.h
//
// R_y(angle) applied to one 3-vector, (x, y, z) -> (c x + s z, y, -s x + c z)
// with c = cos(angle), s = sin(angle): the turn RotateRootAboutVertical
// (motion_batch.h) applies with tensor operations, for the inference loops
// (decoder_inference.cc, prior_runtime.cc) that work on raw floats. `out` may
// alias `v`.
#ifndef MOTIONPRIOR_CORE_MODEL_VERTICAL_TURN_H_
#define MOTIONPRIOR_CORE_MODEL_VERTICAL_TURN_H_

namespace motionprior::model {

inline void TurnAboutVertical(float c, float s, const float* v, float* out) {
  const float x = v[0], y = v[1], z = v[2];
  out[0] = c * x + s * z;
  out[1] = y;
  out[2] = -s * x + c * z;
}

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_VERTICAL_TURN_H_
