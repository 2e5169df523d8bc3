# Benchmark programs: they print figures; nothing here is a pass/fail test.
find_package(benchmark CONFIG REQUIRED)
add_executable(lbs_bench lbs_bench.cc)
motionprior_target_defaults(lbs_bench)
target_link_libraries(lbs_bench PRIVATE motionprior_body benchmark::benchmark)

