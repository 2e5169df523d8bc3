// File: completion_runner.h
//
// The work of a completion job: binds a loaded completion::MotionCompleter to
// the JobManager. The stored CompleteRequest becomes core's point clouds and
// options (unset optional fields take core's defaults), core's progress
// callback feeds the job's progress, its cancellation poll reads the job's
// cancel flag, and the resulting latents come back as motionprior.v1.Latents.
//
// Each worker thread runs libtorch with `torch_threads` intra-op threads.
#ifndef MOTIONPRIOR_SERVER_COMPLETION_RUNNER_H_
#define MOTIONPRIOR_SERVER_COMPLETION_RUNNER_H_

#include <memory>

#include "core/completion/completion.h"
#include "core/model/prior_runtime.h"
#include "server/job_manager.h"
#include "server/server_config.h"

namespace motionprior::server {

// Core's options for a request's (resolved) options.
completion::CompletionOptions CompletionOptionsFromProto(const v1::CompletionOptions& options);
completion::CompletionLimits CompletionLimitsFromConfig(const CompletionConfig& config);

// The run function of the server's JobManager. Keeps `runtime` and
// `completer` alive as long as it exists.
JobRunner MakeCompletionRunner(std::shared_ptr<const model::MotionPriorRuntime> runtime,
                               std::shared_ptr<const completion::MotionCompleter> completer,
                               const CompletionConfig& config);

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_COMPLETION_RUNNER_H_
