# The service end to end: a real server on an ephemeral loopback port, the
# client library, a tiny trained checkpoint (tiny_prior.cc).
motionprior_add_test(service_e2e_test
  SOURCES service_e2e_test.cc raw_call.cc tiny_prior.cc
  LIBS motionprior_server_lib motionprior_client motionprior_reflection_proto)

# A test checkpoint of any architecture, for bench/service_load and manual checks.
add_executable(make_test_prior make_test_prior.cc tiny_prior.cc)
motionprior_target_defaults(make_test_prior)
target_link_libraries(make_test_prior PRIVATE motionprior_model motionprior_test_support CLI11::CLI11)

motionprior_add_test(server_process_test
  SOURCES server_process_test.cc server_process.cc tiny_prior.cc
  LIBS motionprior_model motionprior_client)
target_compile_definitions(server_process_test PRIVATE MOTIONPRIOR_SERVER_BINARY="$<TARGET_FILE:motionprior-server>")
add_dependencies(server_process_test motionprior-server)

# The client library, its CLI and the load program must not pull in libtorch.
add_test(NAME client_links_no_torch
  COMMAND sh -c "for b in \"$@\"; do if ldd \"$b\" | grep -i torch; then echo \"$b links libtorch\"; exit 1; fi; done"
          sh $<TARGET_FILE:motionprior> $<$<TARGET_EXISTS:service_load>:$<TARGET_FILE:service_load>>
          $<$<TARGET_EXISTS:jobs_load>:$<TARGET_FILE:jobs_load>>)

motionprior_add_test(cli_test
  SOURCES cli_test.cc tiny_prior.cc
  LIBS motionprior_server_lib)
target_compile_definitions(cli_test PRIVATE MOTIONPRIOR_CLI_BINARY="$<TARGET_FILE:motionprior>")
add_dependencies(cli_test motionprior)

# Completion input files (client/cli/point_cloud_files.h), no server needed.
motionprior_add_test(point_cloud_files_test
  SOURCES point_cloud_files_test.cc
  LIBS motionprior_point_cloud_files)

# The CLI's motion and latents files on malformed input (client/cli/motion_files.h).
motionprior_add_test(motion_files_test
  SOURCES motion_files_test.cc
  LIBS motionprior_cli_files)

# The completion job store on real SQLite files.
find_package(SQLite3 REQUIRED)
motionprior_add_test(job_store_test
  SOURCES job_store_test.cc
  LIBS motionprior_jobs SQLite::SQLite3)

# Admission of tensor work by its size.
motionprior_add_test(work_limiter_test
  SOURCES work_limiter_test.cc
  LIBS motionprior_server_lib)

# The job life cycle when the store's disk fills (an in-process SQLite VFS
# that refuses writes).
motionprior_add_test(job_manager_test
  SOURCES job_manager_test.cc full_disk_vfs.cc
  LIBS motionprior_jobs SQLite::SQLite3)

# Completion jobs end to end (submit/watch/result, cancel, deadlines, lists,
# queue limit, bad input, uploads, restarts, retention) on a real server.
motionprior_add_test(completion_jobs_test
  SOURCES completion_jobs_test.cc job_test_support.cc raw_call.cc tiny_prior.cc
  LIBS motionprior_server_lib motionprior_client motionprior_geometry)

# kill -9 of a real motionprior-server process with running and queued jobs.
motionprior_add_test(jobs_process_test
  SOURCES jobs_process_test.cc job_test_support.cc server_process.cc tiny_prior.cc
  LIBS motionprior_model motionprior_geometry motionprior_client)
target_compile_definitions(jobs_process_test PRIVATE MOTIONPRIOR_SERVER_BINARY="$<TARGET_FILE:motionprior-server>")
add_dependencies(jobs_process_test motionprior-server)

# `motionprior complete` and `motionprior jobs` against a real server.
motionprior_add_test(jobs_cli_test
  SOURCES jobs_cli_test.cc job_test_support.cc tiny_prior.cc
  LIBS motionprior_server_lib motionprior_point_cloud_files motionprior_geometry nlohmann_json::nlohmann_json)
target_compile_definitions(jobs_cli_test PRIVATE MOTIONPRIOR_CLI_BINARY="$<TARGET_FILE:motionprior>")
add_dependencies(jobs_cli_test motionprior)

# The bad-input corpus (bad_inputs/): wire requests and CLI files, each with
# its expected code or exit status, against a real server and the real programs.
motionprior_add_test(bad_input_corpus_test
  SOURCES bad_input_corpus_test.cc raw_call.cc server_process.cc tiny_prior.cc
  LIBS motionprior_server_lib)
target_compile_definitions(bad_input_corpus_test PRIVATE
  MOTIONPRIOR_BAD_INPUTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/bad_inputs"
  MOTIONPRIOR_MODELS_DIR="${PROJECT_SOURCE_DIR}/models"
  MOTIONPRIOR_CLI_BINARY="$<TARGET_FILE:motionprior>"
  MOTIONPRIOR_ENCODE_FILE_BINARY="$<TARGET_FILE:motionprior-encode-file>")
add_dependencies(bad_input_corpus_test motionprior motionprior-encode-file)
