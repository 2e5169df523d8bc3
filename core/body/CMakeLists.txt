add_library(motionprior_body STATIC smpl_skeleton.cc lbs.cc lbs_kernel.cc body_model.cc mesh_io.cc)
# The skinning kernel is the hot loop of training and fitting: optimize it even in Debug builds.
# -Wno-psabi: its 256-bit vectors never cross a call (all inlined), so the ABI note does not apply.
set_source_files_properties(lbs_kernel.cc PROPERTIES COMPILE_OPTIONS "-O3;-Wno-psabi")
motionprior_target_defaults(motionprior_body)
target_link_libraries(motionprior_body PUBLIC motionprior_geometry motionprior_io_tensor motionprior_util absl::status
                      absl::statusor absl::strings absl::str_format)
add_subdirectory(makehuman)
