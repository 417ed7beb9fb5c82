// Shared bodies of the reader fuzz targets: feed bytes to a reader and check its guarantees.
// A jishou::Error is a correct rejection; a crash, a sanitizer report, another exception or a
// broken guarantee (__builtin_trap) is a bug.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>

#include "engine/cloud_io.hpp"
#include "library/error.hpp"
#include "library/mesh_io.hpp"

namespace jishou::fuzz {

// read_mesh_bytes(format): every index in range, every vertex finite, counts consistent.
inline void check_mesh_reader(const std::uint8_t* data, std::size_t size, const char* format) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    MeshFileInfo info;
    const Mesh mesh = read_mesh_bytes(bytes, std::string("fuzz.") + format, format, &info);
    for (const auto& f : mesh.faces)
      for (const std::uint32_t i : f)
        if (i >= mesh.vertices.size()) __builtin_trap();
    for (const auto& v : mesh.vertices)
      if (!v.allFinite()) __builtin_trap();
    if (mesh.faces.empty() || mesh.faces.size() + info.dropped_bad_index + info.dropped_degenerate +
                                      info.dropped_nonfinite != info.triangles_read)
      __builtin_trap();
  } catch (const Error&) {
  }
}

// read_cloud_bytes(format): counts consistent, normals per point or none, non-finite points dropped.
inline void check_cloud_reader(const std::uint8_t* data, std::size_t size, const char* format) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    CloudFileInfo info;
    const Cloud c = read_cloud_bytes(bytes, std::string("fuzz.") + format, format, &info);
    if (info.points != c.size()) __builtin_trap();
    if (!c.normals.empty() && c.normals.size() != c.size()) __builtin_trap();
    for (const auto& p : c.points)
      if (!p.allFinite()) __builtin_trap();
  } catch (const Error&) {
  }
}

}  // namespace jishou::fuzz
