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
