# What serving a completion needs (the server links this): the point-cloud
# sequence, the initialization encoder, the per-frame start and its pose
# prior, and the latent optimization.
add_library(motionprior_completion STATIC point_cloud_sequence.cc completion.cc init_encoder.cc per_frame_fit.cc
            pose_prior.cc segment_repair.cc)
motionprior_target_defaults(motionprior_completion)
target_link_libraries(motionprior_completion PUBLIC motionprior_model motionprior_geometry motionprior_body
                      motionprior_motion absl::status absl::statusor absl::strings absl::str_format
                      PRIVATE nlohmann_json::nlohmann_json)

# Offline only (tools, benchmarks, tests): synthetic point clouds from motion,
# training the initialization encoder, and the completion evaluation with its
# figures.
add_library(motionprior_completion_offline STATIC synthetic_clouds.cc init_encoder_trainer.cc completion_evaluation.cc)
motionprior_target_defaults(motionprior_completion_offline)
target_link_libraries(motionprior_completion_offline PUBLIC motionprior_completion motionprior_render absl::status
                      absl::statusor
                      absl::strings absl::str_format)
