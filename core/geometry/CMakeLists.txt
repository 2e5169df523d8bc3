add_library(motionprior_geometry STATIC rotations.cc kinematics.cc)
motionprior_target_defaults(motionprior_geometry)
target_link_libraries(motionprior_geometry PUBLIC motionprior_torch absl::status absl::strings)
