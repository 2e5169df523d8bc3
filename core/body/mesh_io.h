// File: mesh_io.h
//
// Writes triangle meshes for viewing in any mesh viewer (Blender, MeshLab):
// Wavefront OBJ (text) and PLY (binary little-endian). Vertices [V, 3] in
// metres, faces [F, 3] zero-based vertex indices.
#ifndef MOTIONPRIOR_CORE_BODY_MESH_IO_H_
#define MOTIONPRIOR_CORE_BODY_MESH_IO_H_

#include <ATen/core/Tensor.h>

#include <string>

#include "absl/status/status.h"

namespace motionprior::body {

absl::Status WriteObj(const std::string& path, const at::Tensor& vertices, const at::Tensor& faces);
absl::Status WritePly(const std::string& path, const at::Tensor& vertices, const at::Tensor& faces);
// Chooses OBJ or PLY from the extension of `path` (".obj" / ".ply").
absl::Status WriteMesh(const std::string& path, const at::Tensor& vertices, const at::Tensor& faces);

}  // namespace motionprior::body

#endif  // MOTIONPRIOR_CORE_BODY_MESH_IO_H_
