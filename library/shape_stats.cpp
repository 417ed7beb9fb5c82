#include "library/shape_stats.hpp"

#include <cmath>

namespace jishou {
namespace {

// The 10 monomials of degree 3 in (x, y, z), in the order x^3 y^3 z^3 x^2y x^2z y^2x y^2z z^2x z^2y xyz.
std::array<double, 10> cubic(const Eigen::Vector3d& d) {
  const double x = d.x(), y = d.y(), z = d.z();
  return {x * x * x, y * y * y, z * z * z, x * x * y, x * x * z, y * y * x, y * y * z, z * z * x, z * z * y, x * y * z};
}

// Exponents of x, y in each monomial above (for the sign under a map).
constexpr int kDegX[10] = {3, 0, 0, 2, 2, 1, 0, 1, 0, 1};
constexpr int kDegY[10] = {0, 3, 0, 1, 0, 2, 2, 0, 1, 1};

}  // namespace

SymmetryMeasures symmetry_measures(const Mesh& mesh) {
  SymmetryMeasures out;
  if (mesh.faces.empty()) return out;
  // Three-point quadrature per triangle (exact for quadratics): points and area weights.
  double area = 0;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  auto corners = [&](const std::array<std::uint32_t, 3>& f) {
    return std::array<Eigen::Vector3d, 3>{mesh.vertices[f[0]].cast<double>(), mesh.vertices[f[1]].cast<double>(),
                                          mesh.vertices[f[2]].cast<double>()};
  };
  for (const auto& f : mesh.faces) {
    const auto p = corners(f);
    const double a = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
    area += a;
    c += a * (p[0] + p[1] + p[2]) / 3.0;
  }
  if (!(area > 0)) return out;
  c /= area;
  std::array<double, 10> m{};
  for (const auto& f : mesh.faces) {
    const auto p = corners(f);
    const double a = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d q = (4.0 * p[k] + p[(k + 1) % 3] + p[(k + 2) % 3]) / 6.0 - c;
      const auto mono = cubic(q);
      for (int i = 0; i < 10; ++i) m[i] += a / 3.0 * mono[i];
    }
  }
  for (int i = 0; i < 10; ++i) {
    const double len = std::cbrt(std::abs(m[i] / area));
    if (kDegX[i] % 2) out.mirror_x = std::max(out.mirror_x, len);
    if (kDegY[i] % 2) out.mirror_y = std::max(out.mirror_y, len);
    if ((kDegX[i] + kDegY[i]) % 2) out.half_turn_z = std::max(out.half_turn_z, len);
  }
  return out;
}

std::array<double, 19> shape_descriptor(const Mesh& mesh) {
  std::array<double, 19> d{};
  if (mesh.vertices.empty()) return d;
  const auto [lo, hi] = mesh.local_bounds();
  const Eigen::Vector3d l = lo.cast<double>();
  Eigen::Vector3d ext = (hi - lo).cast<double>();
  for (int i = 0; i < 3; ++i)
    if (!(ext[i] > 0)) ext[i] = 1;
  const double n = double(mesh.vertices.size());
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& v : mesh.vertices) c += (v.cast<double>() - l).cwiseQuotient(ext);
  c /= n;
  std::array<double, 6> second{};
  std::array<double, 10> third{};
  for (const auto& v : mesh.vertices) {
    const Eigen::Vector3d q = (v.cast<double>() - l).cwiseQuotient(ext) - c;
    second[0] += q.x() * q.x();
    second[1] += q.y() * q.y();
    second[2] += q.z() * q.z();
    second[3] += q.x() * q.y();
    second[4] += q.x() * q.z();
    second[5] += q.y() * q.z();
    const auto mono = cubic(q);
    for (int i = 0; i < 10; ++i) third[i] += mono[i];
  }
  for (int i = 0; i < 3; ++i) d[i] = c[i];
  for (int i = 0; i < 6; ++i) d[3 + i] = second[i] / n;
  for (int i = 0; i < 10; ++i) d[9 + i] = third[i] / n;
  return d;
}

}  // namespace jishou
