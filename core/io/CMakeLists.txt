add_library(motionprior_io STATIC npy.cc npz.cc npy_tensor.cc gzip_file.cc)
motionprior_target_defaults(motionprior_io)
target_link_libraries(motionprior_io
  PUBLIC motionprior_util absl::status absl::statusor absl::strings
  PRIVATE PkgConfig::LIBZIP ZLIB::ZLIB)
