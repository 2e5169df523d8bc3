#include "core/body/mesh_io.h"

#include <ATen/ATen.h>

#include <cstdio>
#include <fstream>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace motionprior::body {
namespace {

absl::Status CheckMesh(const std::string& path, const at::Tensor& vertices, const at::Tensor& faces) {
  if (!vertices.defined() || vertices.dim() != 2 || vertices.size(1) != 3) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": vertices must be [V, 3]"));
  }
  if (!faces.defined() || faces.dim() != 2 || faces.size(1) != 3) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": faces must be [F, 3]"));
  }
  if (faces.numel() > 0 && (faces.min().item<int64_t>() < 0 || faces.max().item<int64_t>() >= vertices.size(0))) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": face indices out of range"));
  }
  return absl::OkStatus();
}

// Writes to path + ".tmp" through `write`, then renames into place.
template <typename WriteFn>
absl::Status WriteAtomically(const std::string& path, WriteFn write) {
  const std::string temp = path + ".tmp";
  {
    std::ofstream out(temp, std::ios::binary);
    if (!out) return absl::PermissionDeniedError(absl::StrCat(path, ": cannot open for writing"));
    write(out);
    out.flush();
    if (!out) {
      std::remove(temp.c_str());
      return absl::DataLossError(absl::StrCat(path, ": write failed"));
    }
  }
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    std::remove(temp.c_str());
    return absl::PermissionDeniedError(absl::StrCat(path, ": cannot rename into place"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status WriteObj(const std::string& path, const at::Tensor& vertices, const at::Tensor& faces) {
  if (absl::Status s = CheckMesh(path, vertices, faces); !s.ok()) return s;
  const at::Tensor v = vertices.detach().to(at::kDouble).contiguous();
  const at::Tensor f = faces.to(at::kLong).contiguous();
  return WriteAtomically(path, [&](std::ofstream& out) {
    out << "# motionprior mesh: " << v.size(0) << " vertices, " << f.size(0) << " triangles, metres, Y up\n";
    const double* pv = v.data_ptr<double>();
    for (int64_t i = 0; i < v.size(0); ++i) {
      out << absl::StrFormat("v %.6f %.6f %.6f\n", pv[3 * i], pv[3 * i + 1], pv[3 * i + 2]);
    }
    const int64_t* pf = f.data_ptr<int64_t>();
    for (int64_t i = 0; i < f.size(0); ++i) {
      out << "f " << pf[3 * i] + 1 << ' ' << pf[3 * i + 1] + 1 << ' ' << pf[3 * i + 2] + 1 << '\n';
    }
  });
}

absl::Status WritePly(const std::string& path, const at::Tensor& vertices, const at::Tensor& faces) {
  if (absl::Status s = CheckMesh(path, vertices, faces); !s.ok()) return s;
  const at::Tensor v = vertices.detach().to(at::kFloat).contiguous();
  const at::Tensor f = faces.to(at::kInt).contiguous();
  return WriteAtomically(path, [&](std::ofstream& out) {
    out << "ply\nformat binary_little_endian 1.0\ncomment motionprior mesh, metres, Y up\n"
        << "element vertex " << v.size(0) << "\nproperty float x\nproperty float y\nproperty float z\n"
        << "element face " << f.size(0) << "\nproperty list uchar int vertex_indices\nend_header\n";
    out.write(reinterpret_cast<const char*>(v.data_ptr<float>()), v.numel() * sizeof(float));
    const int32_t* pf = f.data_ptr<int32_t>();
    const unsigned char three = 3;
    for (int64_t i = 0; i < f.size(0); ++i) {
      out.write(reinterpret_cast<const char*>(&three), 1);
      out.write(reinterpret_cast<const char*>(pf + 3 * i), 3 * sizeof(int32_t));
    }
  });
}

absl::Status WriteMesh(const std::string& path, const at::Tensor& vertices, const at::Tensor& faces) {
  const std::string lower = absl::AsciiStrToLower(path);
  if (absl::EndsWith(lower, ".obj")) return WriteObj(path, vertices, faces);
  if (absl::EndsWith(lower, ".ply")) return WritePly(path, vertices, faces);
  return absl::InvalidArgumentError(absl::StrCat(path, ": unknown mesh format (use .obj or .ply)"));
}

}  // namespace motionprior::body
