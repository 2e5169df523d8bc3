add_library(motionprior_model STATIC options.cc time_features.cc encoder.cc decoder.cc decoder_inference.cc motion_prior.cc
            motion_batch.cc losses.cc latent_refinement.cc checkpoint.cc joint_rig.cc foot_height.cc prior_runtime.cc
            sequence_prior.cc sequence_prior_checkpoint.cc module_archive.cc device.cc)
motionprior_target_defaults(motionprior_model)
target_link_libraries(motionprior_model PUBLIC motionprior_motion motionprior_body motionprior_util
                      nlohmann_json::nlohmann_json absl::status absl::statusor absl::strings)
