cmake_minimum_required(VERSION 3.25)
project(motionprior VERSION 0.1.0 LANGUAGES CXX)

# libtorch 1.13's headers are C++17 (a newer libtorch for the GPU build may ask
# for more: -DCMAKE_CXX_STANDARD=20).
if(NOT DEFINED CMAKE_CXX_STANDARD)
  set(CMAKE_CXX_STANDARD 17)
endif()
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(MOTIONPRIOR_BUILD_TESTS "Build the GoogleTest suites" ON)
option(MOTIONPRIOR_BUILD_BENCH "Build the benchmark programs" ON)
option(MOTIONPRIOR_FUZZ "Build the libFuzzer targets in fuzz/ (clang; the fuzz preset)" OFF)
# The GPU training build (tools/gpu/train_on_gpu.sh): core and the offline
# training and evaluation tools against any libtorch (a CUDA one from a
# PyTorch installation), without gRPC, protobuf, spdlog, the server, the
# client, tests or benchmarks, and without pkg-config.
option(MOTIONPRIOR_TRAINING_ONLY "Build core and the training tools only" OFF)
if(MOTIONPRIOR_TRAINING_ONLY)
  set(MOTIONPRIOR_BUILD_TESTS OFF)
  set(MOTIONPRIOR_BUILD_BENCH OFF)
  set(MOTIONPRIOR_FUZZ OFF)
endif()

# Project code is warning-clean under -Wall -Wextra; third-party headers are
# included as SYSTEM so their warnings do not drown ours.
set(MOTIONPRIOR_WARNINGS -Wall -Wextra)

find_package(Torch REQUIRED)
find_package(absl CONFIG REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(nanoflann REQUIRED)
if(NOT MOTIONPRIOR_TRAINING_ONLY)
  find_package(spdlog CONFIG REQUIRED)
  find_package(Protobuf REQUIRED)
  find_package(gRPC CONFIG REQUIRED)
  # libzip's CMake config is broken on bookworm (it expects zipcmp): pkg-config.
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
else()
  # Extracted packages carry .pc files with the wrong prefix, and a GPU image
  # may have no pkg-config: look for the header and library directly.
  find_path(LIBZIP_INCLUDE_DIR zip.h REQUIRED)
  find_library(LIBZIP_LIBRARY zip REQUIRED)
  add_library(PkgConfig::LIBZIP UNKNOWN IMPORTED)
  set_target_properties(PkgConfig::LIBZIP PROPERTIES IMPORTED_LOCATION "${LIBZIP_LIBRARY}"
                        INTERFACE_INCLUDE_DIRECTORIES "${LIBZIP_INCLUDE_DIR}")
endif()

# Torch's exported flags carry -D_GLIBCXX_USE_CXX11_ABI; keep them, and mark its
# include folders SYSTEM.
add_library(motionprior_torch INTERFACE)
target_link_libraries(motionprior_torch INTERFACE ${TORCH_LIBRARIES})
target_include_directories(motionprior_torch SYSTEM INTERFACE ${TORCH_INCLUDE_DIRS})

# Every project target includes from the repository root: "core/body/body_model.h".
function(motionprior_target_defaults target)
  target_compile_options(${target} PRIVATE ${MOTIONPRIOR_WARNINGS})
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR})
endfunction()

add_subdirectory(core)
add_subdirectory(tools)
if(NOT MOTIONPRIOR_TRAINING_ONLY)
  add_subdirectory(proto)
  add_subdirectory(server)
  add_subdirectory(client)
endif()

if(MOTIONPRIOR_BUILD_TESTS)
  find_package(GTest CONFIG REQUIRED)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(client/python)  # the Python client's pytest suite (client/python/README.md)
  add_subdirectory(deploy)         # the Kubernetes manifests' check (deploy/k8s/validate.py)
endif()
if(MOTIONPRIOR_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(MOTIONPRIOR_FUZZ)
  add_subdirectory(fuzz)
endif()
