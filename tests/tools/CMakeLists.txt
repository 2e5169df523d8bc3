# The shared program support (tools/support/program.h).
motionprior_add_test(program_test SOURCES program_test.cc LIBS motionprior_program CLI11::CLI11)

# Every program's exit codes and flag spellings, run as built.
motionprior_add_test(exit_codes_test SOURCES exit_codes_test.cc LIBS absl::strings)
target_compile_definitions(exit_codes_test PRIVATE
  MOTIONPRIOR_TOOLS_DIR="$<TARGET_FILE_DIR:motionprior-train>"
  MOTIONPRIOR_CLI_BINARY="$<TARGET_FILE:motionprior>"
  MOTIONPRIOR_SERVER_BINARY="$<TARGET_FILE:motionprior-server>")
add_dependencies(exit_codes_test motionprior motionprior-server motionprior-body motionprior-build-body-model
                 motionprior-render-body motionprior-import motionprior-build-corpus motionprior-corpus-stats
                 motionprior-train motionprior-export-weights motionprior-evaluate motionprior-encode-file
                 motionprior-train-init-encoder motionprior-evaluate-completion motionprior-sample-clouds
                 motionprior-complete motionprior-train-sequence-prior motionprior-evaluate-sampling motionprior-render)

# motionprior-complete and motionprior-sample-clouds as a user runs them.
motionprior_add_test(complete_tool_test SOURCES complete_tool_test.cc
                     LIBS motionprior_completion_offline motionprior_io)
target_compile_definitions(complete_tool_test PRIVATE MOTIONPRIOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           MOTIONPRIOR_COMPLETE_BINARY="$<TARGET_FILE:motionprior-complete>"
                           MOTIONPRIOR_SAMPLE_CLOUDS_BINARY="$<TARGET_FILE:motionprior-sample-clouds>")
add_dependencies(complete_tool_test motionprior-complete motionprior-sample-clouds)

# motionprior-render (film strips of motion files) as a user runs it.
motionprior_add_test(render_tool_test SOURCES render_tool_test.cc LIBS motionprior_motion motionprior_body)
target_compile_definitions(render_tool_test PRIVATE MOTIONPRIOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           MOTIONPRIOR_RENDER_BINARY="$<TARGET_FILE:motionprior-render>")
add_dependencies(render_tool_test motionprior-render)
