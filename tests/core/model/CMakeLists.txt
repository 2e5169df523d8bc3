motionprior_add_test(model_test SOURCES model_test.cc latent_refinement_test.cc sequence_prior_test.cc
                     LIBS motionprior_model motionprior_test_body)
target_compile_definitions(model_test PRIVATE MOTIONPRIOR_EXPORT_WEIGHTS_BINARY="$<TARGET_FILE:motionprior-export-weights>")
add_dependencies(model_test motionprior-export-weights)
motionprior_add_test(inference_path_test SOURCES inference_path_test.cc LIBS motionprior_model motionprior_test_body)
target_compile_definitions(inference_path_test PRIVATE MOTIONPRIOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
