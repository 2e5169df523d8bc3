# The light client: gRPC + protobuf + abseil, no libtorch (checked below at
# build time by tests/server's client_links_no_torch test and with ldd).
add_library(motionprior_client STATIC motionprior_client.cc completion_calls.cc wire.cc)
motionprior_target_defaults(motionprior_client)
target_link_libraries(motionprior_client PUBLIC motionprior_proto absl::status absl::statusor absl::strings)

# .npy/.npz without motionprior_io (which links libtorch through
# motionprior_util): the two sources are torch-free.
add_library(motionprior_npz_lite STATIC ${PROJECT_SOURCE_DIR}/core/io/npy.cc ${PROJECT_SOURCE_DIR}/core/io/npz.cc)
motionprior_target_defaults(motionprior_npz_lite)
target_link_libraries(motionprior_npz_lite PUBLIC absl::status absl::statusor absl::strings PRIVATE PkgConfig::LIBZIP)

# Completion input files (cli/point_cloud_files.h: .npz, folders of .ply /
# .xyz): torch-free and without gRPC, so tools that link core can reuse them.
add_library(motionprior_point_cloud_files STATIC cli/point_cloud_files.cc cli/npy_values.cc cli/plain_files.cc)
motionprior_target_defaults(motionprior_point_cloud_files)
target_link_libraries(motionprior_point_cloud_files PUBLIC motionprior_npz_lite absl::status absl::statusor absl::strings)

# The CLI's file formats (cli/motion_files.h), also used by
# tools/motionprior-encode-file.
add_library(motionprior_cli_files STATIC cli/motion_files.cc cli/job_output.cc)
motionprior_target_defaults(motionprior_cli_files)
target_link_libraries(motionprior_cli_files PUBLIC motionprior_client motionprior_point_cloud_files motionprior_npz_lite
                      nlohmann_json::nlohmann_json PRIVATE absl::str_format)

# The motionprior CLI.
add_executable(motionprior cli/main.cc)
motionprior_target_defaults(motionprior)
target_link_libraries(motionprior PRIVATE motionprior_cli_files CLI11::CLI11)
