# motionprior_proto: the generated messages and stubs of motionprior.v1 plus
# the client side of grpc.health.v1. gRPC + protobuf only: no libtorch, so the
# client library stays light.
#
# protoc is called directly: protobuf_generate() computes wrong output paths
# for this layout on CMake 3.25 (TOOLCHAIN.md).
set(MOTIONPRIOR_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${MOTIONPRIOR_PROTO_OUT})
# grpc-proto ships health.proto (the server's own health service is built into
# libgrpc++ without these generated messages, so there is no clash).
find_path(MOTIONPRIOR_GRPC_PROTO_DIR grpc/health/v1/health.proto
          PATHS /usr/share/grpc-proto /usr/local/share/grpc-proto REQUIRED)

# motionprior_generate_proto(<import root> <file relative to it>)
function(motionprior_generate_proto root rel out_srcs)
  get_filename_component(dir ${rel} DIRECTORY)
  get_filename_component(stem ${rel} NAME_WE)
  set(base ${MOTIONPRIOR_PROTO_OUT}/${dir}/${stem})
  set(outs ${base}.pb.cc ${base}.pb.h ${base}.grpc.pb.cc ${base}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND protobuf::protoc
            --proto_path=${root}
            --cpp_out=${MOTIONPRIOR_PROTO_OUT}
            --grpc_out=${MOTIONPRIOR_PROTO_OUT}
            --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
            ${root}/${rel}
    DEPENDS ${root}/${rel} protobuf::protoc gRPC::grpc_cpp_plugin
    COMMENT "protoc ${rel}"
    VERBATIM)
  set(${out_srcs} ${base}.pb.cc ${base}.grpc.pb.cc PARENT_SCOPE)
endfunction()

motionprior_generate_proto(${CMAKE_CURRENT_SOURCE_DIR} motionprior/v1/motion_prior.proto MP_SRCS)
motionprior_generate_proto(${MOTIONPRIOR_GRPC_PROTO_DIR} grpc/health/v1/health.proto HEALTH_SRCS)

add_library(motionprior_proto STATIC ${MP_SRCS} ${HEALTH_SRCS})
# Generated code: included as SYSTEM, no project warnings.
target_include_directories(motionprior_proto SYSTEM PUBLIC ${MOTIONPRIOR_PROTO_OUT})
target_link_libraries(motionprior_proto PUBLIC gRPC::grpc++ protobuf::libprotobuf)

# Server reflection's messages and service bases (server/reflection_service.h),
# for the server only. Not gRPC::grpc++_reflection: its plugin answers from
# every descriptor in the binary, and its generated v1alpha messages would
# clash with these.
motionprior_generate_proto(${MOTIONPRIOR_GRPC_PROTO_DIR} grpc/reflection/v1/reflection.proto REFLECTION_V1_SRCS)
motionprior_generate_proto(${MOTIONPRIOR_GRPC_PROTO_DIR} grpc/reflection/v1alpha/reflection.proto
                           REFLECTION_V1ALPHA_SRCS)
add_library(motionprior_reflection_proto STATIC ${REFLECTION_V1_SRCS} ${REFLECTION_V1ALPHA_SRCS})
target_include_directories(motionprior_reflection_proto SYSTEM PUBLIC ${MOTIONPRIOR_PROTO_OUT})
target_link_libraries(motionprior_reflection_proto PUBLIC gRPC::grpc++ protobuf::libprotobuf)
