# The client library and the `motionprior` CLI.

# The light client programs must not pull in libtorch.
add_test(NAME client_links_no_torch
  COMMAND sh -c "for b in \"$@\"; do if ldd \"$b\" | grep -i torch; then echo \"$b links libtorch\"; exit 1; fi; done"
          sh $<TARGET_FILE:motionprior> $<$<TARGET_EXISTS:service_load>:$<TARGET_FILE:service_load>>
          $<$<TARGET_EXISTS:jobs_load>:$<TARGET_FILE:jobs_load>>)

# The CLI's motion and latents files on malformed input (client/cli/motion_files.h); torch-free.
motionprior_add_test(motion_files_test
  SOURCES motion_files_test.cc
  LIBS motionprior_cli_files)

# The CLI against a real server.
motionprior_add_test(cli_test
  SOURCES cli_test.cc
  LIBS motionprior_test_server)
target_compile_definitions(cli_test PRIVATE MOTIONPRIOR_CLI_BINARY="$<TARGET_FILE:motionprior>")
add_dependencies(cli_test motionprior)

# `motionprior complete` and `motionprior jobs` against a real server.
motionprior_add_test(jobs_cli_test
  SOURCES jobs_cli_test.cc
  LIBS motionprior_test_server motionprior_test_jobs nlohmann_json::nlohmann_json)
target_compile_definitions(jobs_cli_test PRIVATE MOTIONPRIOR_CLI_BINARY="$<TARGET_FILE:motionprior>")
add_dependencies(jobs_cli_test motionprior)

# `motionprior complete --batch DIR` against a real server (queue capacity 1).
motionprior_add_test(batch_complete_test
  SOURCES batch_complete_test.cc
  LIBS motionprior_test_server motionprior_test_jobs nlohmann_json::nlohmann_json)
target_compile_definitions(batch_complete_test PRIVATE MOTIONPRIOR_CLI_BINARY="$<TARGET_FILE:motionprior>")
add_dependencies(batch_complete_test motionprior)
