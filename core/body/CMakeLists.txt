add_library(motionprior_body STATIC smpl_skeleton.cc lbs.cc body_model.cc mesh_io.cc)
motionprior_target_defaults(motionprior_body)
target_link_libraries(motionprior_body PUBLIC motionprior_geometry motionprior_io motionprior_util absl::status
                      absl::statusor absl::strings absl::str_format)
add_subdirectory(makehuman)
