#include "library/mesh.hpp"

#include <Eigen/Geometry>

namespace jishou {

std::pair<Eigen::Vector3f, Eigen::Vector3f> Mesh::local_bounds() const {
  if (vertices.empty()) return {Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero()};
  Eigen::Vector3f lo = vertices[0], hi = vertices[0];
  for (const auto& v : vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  return {lo, hi};
}

double Mesh::area() const {
  double a = 0.0;
  for (const auto& f : faces) {
    const Eigen::Vector3d p0 = vertices[f[0]].cast<double>();
    const Eigen::Vector3d e1 = vertices[f[1]].cast<double>() - p0;
    const Eigen::Vector3d e2 = vertices[f[2]].cast<double>() - p0;
    a += 0.5 * e1.cross(e2).norm();
  }
  return a;
}

}  // namespace jishou
