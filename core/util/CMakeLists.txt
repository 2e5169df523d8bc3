add_library(motionprior_util STATIC torch_boundary.cc)
motionprior_target_defaults(motionprior_util)
target_link_libraries(motionprior_util PUBLIC motionprior_torch absl::status absl::statusor absl::strings)
