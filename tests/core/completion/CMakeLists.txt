motionprior_add_test(per_frame_fit_test SOURCES per_frame_fit_test.cc LIBS motionprior_completion)
target_compile_definitions(per_frame_fit_test PRIVATE MOTIONPRIOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
motionprior_add_test(completion_evaluation_test SOURCES completion_evaluation_test.cc LIBS motionprior_completion)
target_compile_definitions(completion_evaluation_test PRIVATE MOTIONPRIOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
motionprior_add_test(completion_test SOURCES completion_test.cc LIBS motionprior_completion)
target_compile_definitions(completion_test PRIVATE MOTIONPRIOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
motionprior_add_test(complete_tool_test SOURCES complete_tool_test.cc
                     LIBS motionprior_completion motionprior_point_cloud_files)
target_compile_definitions(complete_tool_test PRIVATE MOTIONPRIOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           MOTIONPRIOR_COMPLETE_BINARY="$<TARGET_FILE:motionprior-complete>"
                           MOTIONPRIOR_SAMPLE_CLOUDS_BINARY="$<TARGET_FILE:motionprior-sample-clouds>")
add_dependencies(complete_tool_test motionprior-complete motionprior-sample-clouds)
