# Status macros (MP_RETURN_IF_ERROR, MP_ASSIGN_OR_RETURN): header only and
# torch-free, for every layer, the client's file formats included.
add_library(motionprior_status INTERFACE)
target_include_directories(motionprior_status INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(motionprior_status INTERFACE absl::status absl::statusor)

add_library(motionprior_util STATIC torch_boundary.cc process_setup.cc)
motionprior_target_defaults(motionprior_util)
target_link_libraries(motionprior_util PUBLIC motionprior_status motionprior_torch absl::status absl::statusor
                      absl::strings)
