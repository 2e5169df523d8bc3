#include "tools/support/corpus_inputs.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"

namespace motionprior::tools {

absl::Status CheckCorpusBodyModel(const motion::Corpus& corpus, const std::string& corpus_path,
                                  const body::BodyModel& body, const std::string& body_path) {
  if (corpus.body_model_fingerprint.empty() || corpus.body_model_fingerprint == body.fingerprint()) {
    return absl::OkStatus();
  }
  return absl::InvalidArgumentError(absl::StrCat(corpus_path, " was retargeted to body model ", corpus.body_model,
                                                 ", not ", body_path, " (", body.name(), ")"));
}

absl::StatusOr<BodyAndCorpus> LoadBodyAndCorpus(const std::string& body_path, const std::string& corpus_path) {
  MP_ASSIGN_OR_RETURN(body::BodyModel body, body::BodyModel::Load(body_path));
  MP_ASSIGN_OR_RETURN(motion::Corpus corpus, motion::LoadCorpus(corpus_path));
  MP_RETURN_IF_ERROR(CheckCorpusBodyModel(corpus, corpus_path, body, body_path));
  return BodyAndCorpus{std::move(body), std::move(corpus)};
}

absl::StatusOr<EvaluationInputs> LoadEvaluationInputs(const std::string& body_path, const std::string& corpus_path,
                                                      const std::string& split_name) {
  MP_ASSIGN_OR_RETURN(const motion::Split split, motion::ParseSplit(split_name));
  MP_ASSIGN_OR_RETURN(BodyAndCorpus loaded, LoadBodyAndCorpus(body_path, corpus_path));
  return EvaluationInputs{std::move(loaded.body), std::move(loaded.corpus), split};
}

absl::StatusOr<std::unique_ptr<ImportInputs>> LoadImportInputs(const std::string& body_path,
                                                               const std::string& joint_map_dir) {
  MP_ASSIGN_OR_RETURN(body::BodyModel body, body::BodyModel::Load(body_path));
  MP_ASSIGN_OR_RETURN(motion::RetargetTarget target, motion::RetargetTarget::FromBodyModel(body));
  MP_ASSIGN_OR_RETURN(motion::JointMapLibrary maps, motion::JointMapLibrary::Load(joint_map_dir));
  return std::make_unique<ImportInputs>(ImportInputs{std::move(body), std::move(target), std::move(maps)});
}

}  // namespace motionprior::tools
