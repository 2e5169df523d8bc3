motionprior_add_test(per_frame_fit_test SOURCES per_frame_fit_test.cc LIBS motionprior_completion motionprior_test_body)
target_compile_definitions(per_frame_fit_test PRIVATE MOTIONPRIOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
motionprior_add_test(completion_evaluation_test SOURCES completion_evaluation_test.cc
                     LIBS motionprior_completion_offline motionprior_test_body)
target_compile_definitions(completion_evaluation_test PRIVATE MOTIONPRIOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
motionprior_add_test(completion_test SOURCES completion_test.cc
                     LIBS motionprior_completion_offline motionprior_test_body)
target_compile_definitions(completion_test PRIVATE MOTIONPRIOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
motionprior_add_test(segment_repair_test SOURCES segment_repair_test.cc LIBS motionprior_completion)
