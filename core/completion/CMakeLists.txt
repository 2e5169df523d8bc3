add_library(motionprior_completion STATIC point_cloud_sequence.cc completion.cc init_encoder.cc init_encoder_trainer.cc synthetic_clouds.cc
            per_frame_fit.cc pose_prior.cc completion_evaluation.cc)
motionprior_target_defaults(motionprior_completion)
target_link_libraries(motionprior_completion PUBLIC motionprior_model motionprior_geometry motionprior_body
                      motionprior_motion motionprior_render nlohmann_json::nlohmann_json absl::status absl::statusor absl::strings
                      absl::str_format)
