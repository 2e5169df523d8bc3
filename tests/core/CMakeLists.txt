add_subdirectory(io)
add_subdirectory(geometry)
add_subdirectory(body)
add_subdirectory(motion)
