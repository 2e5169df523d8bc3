add_library(motionprior_geometry STATIC rotations.cc kinematics.cc surface_sampling.cc
            nearest_neighbors.cc chamfer.cc farthest_point_sampling.cc)
motionprior_target_defaults(motionprior_geometry)
target_link_libraries(motionprior_geometry PUBLIC motionprior_torch motionprior_util absl::status absl::strings
                      PRIVATE nanoflann::nanoflann)
