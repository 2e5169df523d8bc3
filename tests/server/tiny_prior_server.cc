#include "tests/server/tiny_prior_server.h"

#include <utility>

#include "core/util/status_macros.h"

namespace motionprior::testing {

absl::StatusOr<std::unique_ptr<TinyPriorServer>> TinyPriorServer::Start(const TinyPriorServerOptions& options) {
  std::unique_ptr<TinyPriorServer> fixture(new TinyPriorServer());
  const std::string& dir = fixture->dir_.path();
  MP_ASSIGN_OR_RETURN(fixture->files_, WriteTinyPrior(dir, options.adam_steps));
  model::RuntimeOptions load{.checkpoint = fixture->files_.checkpoint, .body_model = fixture->files_.body_model};
  if (options.sequence_prior) {
    MP_ASSIGN_OR_RETURN(load.sequence_prior, WriteTinySequencePrior(dir, fixture->files_));
  }
  MP_ASSIGN_OR_RETURN(std::unique_ptr<model::MotionPriorRuntime> runtime, model::MotionPriorRuntime::Load(load));
  fixture->runtime_ = std::move(runtime);
  server::ServerConfig config = options.config;
  config.address = "127.0.0.1:0";
  if (!options.job_store_file.empty()) config.completion.store = dir + "/" + options.job_store_file;
  MP_ASSIGN_OR_RETURN(fixture->server_, server::MotionPriorServer::Start(config));
  fixture->server_->SetModel(fixture->runtime_);
  return fixture;
}

}  // namespace motionprior::testing
