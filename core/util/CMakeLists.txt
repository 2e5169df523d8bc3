add_library(motionprior_util STATIC torch_boundary.cc process_setup.cc)
motionprior_target_defaults(motionprior_util)
target_link_libraries(motionprior_util PUBLIC motionprior_torch absl::status absl::statusor absl::strings)
