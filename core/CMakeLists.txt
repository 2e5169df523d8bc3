# core: the network and everything numerical. No gRPC, no protobuf.
# One static library per area, so each area (and its tests) builds and links
# only what it uses.
add_subdirectory(util)
add_subdirectory(io)
add_subdirectory(geometry)
add_subdirectory(body)
add_subdirectory(motion)
add_subdirectory(render)
add_subdirectory(model)
add_subdirectory(train)
add_subdirectory(completion)
