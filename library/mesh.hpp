// Triangle mesh of a template (template frame, metres unless the catalogue says otherwise).
// Vertices are float32 relative to a double-precision `origin`, like engine's Cloud.
#pragma once
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace jishou {

struct Mesh {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // added to every vertex (full coordinates)
  std::vector<Eigen::Vector3f> vertices;              // local coordinates
  std::vector<std::array<std::uint32_t, 3>> faces;    // triangles, indices into `vertices`

  // Full-precision position of vertex i.
  Eigen::Vector3d vertex(std::size_t i) const { return origin + vertices[i].cast<double>(); }
  // Axis-aligned bounds of the local vertices (min, max); zero box when empty.
  std::pair<Eigen::Vector3f, Eigen::Vector3f> local_bounds() const;
  // Total surface area (m^2).
  double area() const;
};

}  // namespace jishou
