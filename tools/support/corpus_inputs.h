// File: corpus_inputs.h
//
// The inputs the training and evaluation tools share: a body model and a
// corpus retargeted to it, loaded and checked in one place (the check was
// copied into each tool before).
//
//   MP_ASSIGN_OR_RETURN(tools::BodyAndCorpus inputs, tools::LoadBodyAndCorpus(body_path, corpus_path));
#ifndef MOTIONPRIOR_TOOLS_SUPPORT_CORPUS_INPUTS_H_
#define MOTIONPRIOR_TOOLS_SUPPORT_CORPUS_INPUTS_H_

#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/motion/clip_importer.h"
#include "core/motion/corpus.h"

namespace motionprior::tools {

struct BodyAndCorpus {
  body::BodyModel body;
  motion::Corpus corpus;
};

// INVALID_ARGUMENT naming both when the corpus at `corpus_path` was
// retargeted to another body model than `body` (corpora without a recorded
// fingerprint pass).
absl::Status CheckCorpusBodyModel(const motion::Corpus& corpus, const std::string& corpus_path,
                                  const body::BodyModel& body, const std::string& body_path);

// Loads the body model and the corpus, then CheckCorpusBodyModel.
absl::StatusOr<BodyAndCorpus> LoadBodyAndCorpus(const std::string& body_path, const std::string& corpus_path);

// What the evaluation tools read: LoadBodyAndCorpus and the split to
// evaluate by its name (train, validation or test).
struct EvaluationInputs {
  body::BodyModel body;
  motion::Corpus corpus;
  motion::Split split;
};
absl::StatusOr<EvaluationInputs> LoadEvaluationInputs(const std::string& body_path, const std::string& corpus_path,
                                                      const std::string& split_name);

// What the import tools need to turn capture files into BodyMotions: the
// body model, the retargeting target made from it and the joint maps.
// Importer() points into it, so it is loaded behind a pointer that stays put.
struct ImportInputs {
  body::BodyModel body;
  motion::RetargetTarget target;
  motion::JointMapLibrary maps;
  motion::ClipImporter Importer(const motion::RetargetOptions& retarget = {}) const {
    return motion::ClipImporter(&maps, &target, retarget);
  }
};
absl::StatusOr<std::unique_ptr<ImportInputs>> LoadImportInputs(const std::string& body_path,
                                                               const std::string& joint_map_dir);

}  // namespace motionprior::tools

#endif  // MOTIONPRIOR_TOOLS_SUPPORT_CORPUS_INPUTS_H_
