# Fixtures of the service tests, each compiled once.
# raw_call.h: hand-made wire bytes to a server; server_process.h: a real
# motionprior-server process; job_test_support.h: clouds and jobs for the
# completion tests; tiny_prior_server.h: an in-process server with the tiny prior.
add_library(motionprior_test_raw_call STATIC raw_call.cc)
motionprior_target_defaults(motionprior_test_raw_call)
target_link_libraries(motionprior_test_raw_call PUBLIC gRPC::grpc++)

add_library(motionprior_test_server_process STATIC server_process.cc)
motionprior_target_defaults(motionprior_test_server_process)
target_link_libraries(motionprior_test_server_process PUBLIC motionprior_test_support absl::status absl::statusor)

add_library(motionprior_test_jobs STATIC job_test_support.cc)
motionprior_target_defaults(motionprior_test_jobs)
target_link_libraries(motionprior_test_jobs PUBLIC motionprior_model motionprior_geometry motionprior_io)

add_library(motionprior_test_server STATIC tiny_prior_server.cc)
motionprior_target_defaults(motionprior_test_server)
target_link_libraries(motionprior_test_server PUBLIC motionprior_server_lib motionprior_test_prior)

# The service end to end: a real server on an ephemeral loopback port, the
# client library, a tiny trained checkpoint.
motionprior_add_test(service_e2e_test
  SOURCES service_e2e_test.cc
  LIBS motionprior_server_lib motionprior_client motionprior_client_motion motionprior_reflection_proto
       motionprior_test_raw_call motionprior_test_prior)

# A test checkpoint of any architecture, for bench/service_load and manual checks.
add_executable(make_test_prior make_test_prior.cc)
motionprior_target_defaults(make_test_prior)
target_link_libraries(make_test_prior PRIVATE motionprior_test_prior CLI11::CLI11)

motionprior_add_test(server_process_test
  SOURCES server_process_test.cc
  LIBS motionprior_client motionprior_test_server_process motionprior_test_prior)
target_compile_definitions(server_process_test PRIVATE MOTIONPRIOR_SERVER_BINARY="$<TARGET_FILE:motionprior-server>")
add_dependencies(server_process_test motionprior-server)

# The completion job store on real SQLite files.
find_package(SQLite3 REQUIRED)
motionprior_add_test(job_store_test
  SOURCES job_store_test.cc
  LIBS motionprior_jobs SQLite::SQLite3)
# The same store on a real PostgreSQL server, and what replicas sharing it rely on.
motionprior_add_test(postgres_job_store_test
  SOURCES postgres_job_store_test.cc
  LIBS motionprior_jobs motionprior_test_postgres)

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
  SOURCES completion_jobs_test.cc
  LIBS motionprior_server_lib motionprior_client motionprior_test_jobs motionprior_test_raw_call motionprior_test_prior)

# kill -9 of a real motionprior-server process with running and queued jobs.
motionprior_add_test(jobs_process_test
  SOURCES jobs_process_test.cc
  LIBS motionprior_client motionprior_test_jobs motionprior_test_server_process motionprior_test_prior)
target_compile_definitions(jobs_process_test PRIVATE MOTIONPRIOR_SERVER_BINARY="$<TARGET_FILE:motionprior-server>")
add_dependencies(jobs_process_test motionprior-server)

# Replicas: three server processes on one real PostgreSQL server.
motionprior_add_test(replicas_process_test
  SOURCES replicas_process_test.cc
  LIBS motionprior_client motionprior_test_jobs motionprior_test_server_process motionprior_test_prior
       motionprior_test_postgres)
target_compile_definitions(replicas_process_test PRIVATE MOTIONPRIOR_SERVER_BINARY="$<TARGET_FILE:motionprior-server>")
add_dependencies(replicas_process_test motionprior-server)

# The bad-input corpus (bad_inputs/): wire requests and CLI files, each with
# its expected code or exit status, against a real server and the real programs.
motionprior_add_test(bad_input_corpus_test
  SOURCES bad_input_corpus_test.cc
  LIBS motionprior_test_server motionprior_test_raw_call motionprior_test_server_process)
target_compile_definitions(bad_input_corpus_test PRIVATE
  MOTIONPRIOR_BAD_INPUTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/bad_inputs"
  MOTIONPRIOR_MODELS_DIR="${PROJECT_SOURCE_DIR}/models"
  MOTIONPRIOR_CLI_BINARY="$<TARGET_FILE:motionprior>"
  MOTIONPRIOR_ENCODE_FILE_BINARY="$<TARGET_FILE:motionprior-encode-file>")
add_dependencies(bad_input_corpus_test motionprior motionprior-encode-file)

# TLS and mutual TLS over loopback with certificates made by openssl.
motionprior_add_test(tls_test SOURCES tls_test.cc LIBS motionprior_server_lib motionprior_client)

# Bearer tokens, scopes and job owners, over loopback with the tiny prior.
motionprior_add_test(auth_test
  SOURCES auth_test.cc
  LIBS motionprior_server_lib motionprior_client motionprior_test_server motionprior_test_jobs
       motionprior_reflection_proto)

# The Prometheus endpoint: exposition format, the HTTP server, counters that
# move with real calls.
motionprior_add_test(metrics_test
  SOURCES metrics_test.cc
  LIBS motionprior_server_lib motionprior_client motionprior_test_server motionprior_test_jobs
       motionprior_test_raw_call)
target_link_libraries(metrics_test PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(metrics_test PRIVATE MOTIONPRIOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")  # the dashboard
