# A small CPU rasterizer and PNG writer for documentation pictures.
add_library(motionprior_render STATIC png.cc gif.cc rasterizer.cc plot.cc stick_figure.cc)
motionprior_target_defaults(motionprior_render)
target_link_libraries(motionprior_render PUBLIC motionprior_io absl::status absl::statusor absl::strings ZLIB::ZLIB)
