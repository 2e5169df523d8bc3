# Benchmark programs: they print figures; nothing here is a pass/fail test.
find_package(benchmark CONFIG REQUIRED)
add_executable(lbs_bench lbs_bench.cc)
motionprior_target_defaults(lbs_bench)
target_link_libraries(lbs_bench PRIVATE motionprior_body benchmark::benchmark)


# Motion import + retarget throughput over the shared mocap corpus (issue 4).
add_executable(import_bench import_bench.cc)
motionprior_target_defaults(import_bench)
target_link_libraries(import_bench PRIVATE motionprior_motion)

add_executable(model_bench model_bench.cc)
motionprior_target_defaults(model_bench)
target_link_libraries(model_bench PRIVATE motionprior_model benchmark::benchmark)

# Service latency / throughput through the client library (issue 6); needs a running server.
add_executable(service_load service_load.cc)
motionprior_target_defaults(service_load)
target_link_libraries(service_load PRIVATE motionprior_program motionprior_client CLI11::CLI11 absl::strings)

# Chamfer distance for completion (issue 7): forward and forward+backward, 40 frames.
add_executable(chamfer_bench chamfer_bench.cc)
motionprior_target_defaults(chamfer_bench)
target_link_libraries(chamfer_bench PRIVATE motionprior_program motionprior_body motionprior_geometry CLI11::CLI11)

# Decode latency with completion jobs running vs idle (issue 8); needs a running server.
add_executable(jobs_load jobs_load.cc)
motionprior_target_defaults(jobs_load)
target_link_libraries(jobs_load PRIVATE motionprior_program motionprior_client CLI11::CLI11 absl::strings)

# Completion wall time on a 4 s clip and the per-iteration cost split (issue 7).
add_executable(completion_bench completion_bench.cc)
motionprior_target_defaults(completion_bench)
target_link_libraries(completion_bench PRIVATE motionprior_program motionprior_completion_offline CLI11::CLI11)

# Completion jobs per minute over 1-3 replicas on one PostgreSQL store vs one
# server on SQLite, and GetJob's latency on each (issue 16). It runs the tests'
# throwaway PostgreSQL server and server processes, so it needs the tests built.
if(TARGET motionprior_test_postgres)
  add_executable(replicas_load replicas_load.cc)
  motionprior_target_defaults(replicas_load)
  target_link_libraries(replicas_load PRIVATE motionprior_program motionprior_client motionprior_model
                        motionprior_test_jobs motionprior_test_server_process motionprior_test_postgres
                        motionprior_test_support CLI11::CLI11 absl::strings)
  target_compile_definitions(replicas_load PRIVATE MOTIONPRIOR_SERVER_BINARY="$<TARGET_FILE:motionprior-server>")
  add_dependencies(replicas_load motionprior-server)
endif()
