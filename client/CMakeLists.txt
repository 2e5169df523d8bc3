# The light client: gRPC + protobuf + abseil, no libtorch (checked below at
# build time by tests/server's client_links_no_torch test and with ldd).
add_library(motionprior_client STATIC motionprior_client.cc wire.cc)
motionprior_target_defaults(motionprior_client)
target_link_libraries(motionprior_client PUBLIC motionprior_proto absl::status absl::statusor absl::strings)

# .npy/.npz without motionprior_io (which links libtorch through
# motionprior_util): the two sources are torch-free.
add_library(motionprior_npz_lite STATIC ${PROJECT_SOURCE_DIR}/core/io/npy.cc ${PROJECT_SOURCE_DIR}/core/io/npz.cc)
motionprior_target_defaults(motionprior_npz_lite)
target_link_libraries(motionprior_npz_lite PUBLIC absl::status absl::statusor absl::strings PRIVATE PkgConfig::LIBZIP)

# The motionprior CLI (file formats in cli/motion_files.h).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cc)
add_executable(motionprior cli/main.cc cli/motion_files.cc)
motionprior_target_defaults(motionprior)
target_link_libraries(motionprior PRIVATE motionprior_client motionprior_npz_lite CLI11::CLI11 nlohmann_json::nlohmann_json)
endif()
