// File: body_fixtures.h
//
// Body models for tests:
// - MakeBoxBodyModelData(): a small SMPL-layout body model made of boxes
//   skinned to the 24-joint tree, so loader and LBS tests need no outside data.
// - OpenBodyModel(): the shipped open body model (models/open_body.npz),
//   loaded once per test program.
#ifndef MOTIONPRIOR_TESTS_SUPPORT_BODY_FIXTURES_H_
#define MOTIONPRIOR_TESTS_SUPPORT_BODY_FIXTURES_H_

#include <cstdint>
#include <string>

#include "core/body/body_model.h"

namespace motionprior::testing {

struct BoxModelOptions {
  int num_betas = 4;
  bool with_posedirs = false;
  // Blend the weights of the boxes' far corners with the parent joint, so
  // skinning mixes transforms (not only rigid parts).
  bool blend_weights = true;
};

// 24 boxes (8 vertices each, 12 triangles) centred on the SMPL joints of a
// T-posed body about 1.7 m tall; J_regressor averages each box's vertices, so
// rest joints are exactly the box centres.
body::BodyModelData MakeBoxBodyModelData(const BoxModelOptions& options = {});

// Index of the first vertex of joint j's box (its 8 vertices follow).
inline int64_t BoxFirstVertex(int64_t joint) { return joint * 8; }

// The checkout's models/ folder (the shipped body model, prior, encoder).
std::string ModelsDir();

// models/open_body.npz, loaded on first use (a failure to load is a test
// failure, and the program stops).
const body::BodyModel& OpenBodyModel();

}  // namespace motionprior::testing

#endif  // MOTIONPRIOR_TESTS_SUPPORT_BODY_FIXTURES_H_
