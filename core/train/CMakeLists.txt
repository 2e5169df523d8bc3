add_library(motionprior_train STATIC window_sampler.cc evaluation.cc diagnostics.cc trainer.cc training_loop.cc
            sequence_prior_trainer.cc realism.cc)
motionprior_target_defaults(motionprior_train)
target_link_libraries(motionprior_train PUBLIC motionprior_model motionprior_motion motionprior_body absl::status
                      absl::statusor absl::strings absl::str_format)
