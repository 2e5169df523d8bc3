add_library(motionprior_motion STATIC
  body_motion.cc
  text_input.cc
  skeleton_motion.cc
  bvh_import.cc
  asf_amc_import.cc
  joint_map.cc
  joint_map_suggestion.cc
  foot_contacts.cc
  retarget.cc
  retarget_quality.cc
  motion_import.cc
  resample.cc
  augment.cc
  corpus.cc
  manifest.cc
  amass_import.cc
  clip_importer.cc
  corpus_builder.cc
  bvh_export.cc
  gltf_export.cc
  mesh_export.cc
  body_motion_io.cc)
motionprior_target_defaults(motionprior_motion)
target_link_libraries(motionprior_motion
  PUBLIC motionprior_body motionprior_geometry motionprior_io_tensor Eigen3::Eigen absl::status absl::statusor
       absl::strings
         absl::str_format
  PRIVATE nlohmann_json::nlohmann_json ZLIB::ZLIB)
# The joint maps shipped in the source tree are the default folder of every
# tool (a flag overrides it).
target_compile_definitions(motionprior_motion PRIVATE
  MOTIONPRIOR_JOINT_MAP_DIR="${CMAKE_CURRENT_SOURCE_DIR}/joint_maps")
