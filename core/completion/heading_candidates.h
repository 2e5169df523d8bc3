// File: heading_candidates.h
//
// How many facings a completion starts from, 2 pi / kHeadingCandidates apart:
// a wrong-facing start is the main way a fit to clouds goes wrong (front and
// back look alike), and scoring a few candidates costs a handful of forward
// passes. CompletionOptions::starts above it adds nothing, so the service
// refuses more (server/completion_input.cc). Plain C++ (no libtorch), for the
// service's torch-free request checks.
#ifndef MOTIONPRIOR_CORE_COMPLETION_HEADING_CANDIDATES_H_
#define MOTIONPRIOR_CORE_COMPLETION_HEADING_CANDIDATES_H_

namespace motionprior::completion {

inline constexpr int kHeadingCandidates = 8;

}  // namespace motionprior::completion

#endif  // MOTIONPRIOR_CORE_COMPLETION_HEADING_CANDIDATES_H_
