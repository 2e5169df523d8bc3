# Readers for the CC0 MakeHuman / MPFB2 data and the builder of the open
# default body model (tools/build_body_model.cc drives it).
add_library(motionprior_makehuman STATIC
  formats.cc macro_shape.cc source_data.cc t_pose.cc shape_pca.cc joint_regressor.cc
  mesh_reduction.cc open_body_builder.cc pose_check.cc)
motionprior_target_defaults(motionprior_makehuman)
target_link_libraries(motionprior_makehuman PUBLIC motionprior_body Eigen3::Eigen absl::status absl::statusor
                      absl::strings absl::str_format nlohmann_json::nlohmann_json ZLIB::ZLIB motionprior_torch)
