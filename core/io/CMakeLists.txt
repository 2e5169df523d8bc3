# The torch-free file formats: .npy / .npz, gzip, plain text, point-cloud
# sequences (.npz, folders of .ply / .xyz). Used alike by core, the tools, the
# client's CLI and the tests; links neither libtorch nor gRPC (the client's
# client_links_no_torch test holds it to that).
add_library(motionprior_io STATIC npy.cc npz.cc gzip_file.cc plain_files.cc npy_values.cc point_cloud_files.cc)
motionprior_target_defaults(motionprior_io)
target_link_libraries(motionprior_io
  PUBLIC motionprior_status absl::status absl::statusor absl::strings
  PRIVATE PkgConfig::LIBZIP ZLIB::ZLIB)

# The bridge between .npy arrays and tensors (libtorch).
add_library(motionprior_io_tensor STATIC npy_tensor.cc)
motionprior_target_defaults(motionprior_io_tensor)
target_link_libraries(motionprior_io_tensor PUBLIC motionprior_io motionprior_util)
