# libFuzzer targets for every parser that takes outside bytes (issue 18).
# Configured by the `fuzz` preset (clang, ASan + UBSan on every project
# library, -fsanitize=fuzzer on these programs); fuzz/run.sh builds and runs
# them. Seeds: fuzz/corpus/<target>/.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "MOTIONPRIOR_FUZZ needs clang (libFuzzer): use the fuzz preset")
endif()

function(motionprior_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  motionprior_target_defaults(${name})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
endfunction()

# Torch-free: quick to build (CI runs these for a few seconds each).
motionprior_add_fuzzer(npy_fuzzer SOURCES npy_fuzzer.cc LIBS motionprior_io)
motionprior_add_fuzzer(point_cloud_fuzzer SOURCES point_cloud_fuzzer.cc LIBS motionprior_io)
motionprior_add_fuzzer(motion_file_fuzzer SOURCES motion_file_fuzzer.cc LIBS motionprior_cli_files)
motionprior_add_fuzzer(server_config_fuzzer
  SOURCES server_config_fuzzer.cc ${PROJECT_SOURCE_DIR}/server/server_config.cc
  LIBS absl::status absl::statusor absl::strings nlohmann_json::nlohmann_json)

# With libtorch (the importers and the request conversion build most of core).
motionprior_add_fuzzer(bvh_fuzzer SOURCES bvh_fuzzer.cc LIBS motionprior_motion)
motionprior_add_fuzzer(asf_amc_fuzzer SOURCES asf_amc_fuzzer.cc LIBS motionprior_motion)
motionprior_add_fuzzer(request_fuzzer SOURCES request_fuzzer.cc LIBS motionprior_server_lib)
