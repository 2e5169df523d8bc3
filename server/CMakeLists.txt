# The gRPC service: conversion layer, service, health/reflection, server life
# cycle (motionprior_server_lib) and the motionprior-server program.
# Completion jobs: their store (SQLite for one server, PostgreSQL for
# replicas: libsqlite3-dev and libpq-dev in deploy/setup.sh) and life cycle,
# independent of the work a job does (no libtorch).
find_package(SQLite3 REQUIRED)
find_package(PostgreSQL REQUIRED)
add_library(motionprior_jobs STATIC job_store.cc sqlite_job_store.cc postgres_job_store.cc job_manager.cc
            completion_input.cc safe_text.cc)
motionprior_target_defaults(motionprior_jobs)
target_link_libraries(motionprior_jobs
  PUBLIC motionprior_proto absl::status absl::statusor
  PRIVATE SQLite::SQLite3 PostgreSQL::PostgreSQL spdlog::spdlog absl::strings absl::str_format)

# Token digests (SHA-256) and their constant-time comparison: OpenSSL's
# libcrypto, which gRPC's TLS already loads (libssl-dev in deploy/setup.sh).
find_package(OpenSSL REQUIRED)
add_library(motionprior_server_lib STATIC grpc_status.cc server_config.cc convert.cc work_limiter.cc request_log.cc
            token_auth.cc metrics_registry.cc metrics_http_server.cc process_stats.cc server_metrics.cc
            rpc_metrics_interceptor.cc motion_prior_service.cc completion_runner.cc completion_service.cc
            unparsable_request_interceptor.cc reflection_service.cc server.cc)
motionprior_target_defaults(motionprior_server_lib)
target_link_libraries(motionprior_server_lib
  PUBLIC motionprior_proto motionprior_model motionprior_completion motionprior_jobs gRPC::grpc++ absl::status
         absl::statusor absl::strings
  PRIVATE motionprior_reflection_proto spdlog::spdlog nlohmann_json::nlohmann_json OpenSSL::Crypto)

add_executable(motionprior-server main.cc)
motionprior_target_defaults(motionprior-server)
target_link_libraries(motionprior-server PRIVATE motionprior_program motionprior_server_lib CLI11::CLI11 spdlog::spdlog)

# The server links what it serves: no figures, evaluation or training code.
# Checked at configure time over every library it links, directly or not.
function(motionprior_linked_targets target out)
  set(seen "")
  set(queue ${target})
  while(queue)
    list(POP_FRONT queue t)
    string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" t "${t}")
    if(NOT TARGET "${t}" OR "${t}" IN_LIST seen)
      continue()
    endif()
    list(APPEND seen "${t}")
    get_target_property(type "${t}" TYPE)
    set(deps "")
    if(NOT type STREQUAL "INTERFACE_LIBRARY")
      get_target_property(direct "${t}" LINK_LIBRARIES)
      if(direct)
        list(APPEND deps ${direct})
      endif()
    endif()
    get_target_property(interface "${t}" INTERFACE_LINK_LIBRARIES)
    if(interface)
      list(APPEND deps ${interface})
    endif()
    list(APPEND queue ${deps})
  endwhile()
  set(${out} "${seen}" PARENT_SCOPE)
endfunction()
motionprior_linked_targets(motionprior-server server_links)
foreach(offline motionprior_render motionprior_completion_offline motionprior_train)
  if(offline IN_LIST server_links)
    message(FATAL_ERROR "motionprior-server links ${offline}: serving code must not depend on offline code")
  endif()
endforeach()
