# The light client: gRPC + protobuf + abseil, no libtorch (checked below at
# build time by tests/client's client_links_no_torch test and with ldd).
add_library(motionprior_client STATIC motionprior_client.cc completion_calls.cc wire.cc)
motionprior_target_defaults(motionprior_client)
target_link_libraries(motionprior_client PUBLIC motionprior_proto motionprior_io absl::status absl::statusor
                      absl::strings)

# The CLI's file formats (cli/motion_files.h), also used by
# tools/motionprior-encode-file; the torch-free readers they build on
# (.npz, text, point clouds) are core/io's motionprior_io.
add_library(motionprior_cli_files STATIC cli/motion_files.cc cli/job_output.cc)
motionprior_target_defaults(motionprior_cli_files)
target_link_libraries(motionprior_cli_files PUBLIC motionprior_client motionprior_io motionprior_program
                      nlohmann_json::nlohmann_json PRIVATE absl::str_format)

# The motionprior CLI.
add_executable(motionprior cli/main.cc cli/batch_complete.cc)
motionprior_target_defaults(motionprior)
target_link_libraries(motionprior PRIVATE motionprior_program motionprior_cli_files CLI11::CLI11)
