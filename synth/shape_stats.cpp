#include "synth/shape_stats.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace jishou {
namespace {

// The 10 monomials of degree 3 in (x, y, z), in the order x^3 y^3 z^3 x^2y x^2z y^2x y^2z z^2x z^2y xyz.
std::array<double, 10> cubic(const Eigen::Vector3d& d) {
  const double x = d.x(), y = d.y(), z = d.z();
  return {x * x * x, y * y * y, z * z * z, x * x * y, x * x * z, y * y * x, y * y * z, z * z * x, z * z * y, x * y * z};
}


}  // namespace

MirrorMismatch mirror_mismatch(const Mesh& mesh, double distance) {
  MirrorMismatch out;
  if (mesh.faces.empty() || !(distance > 0)) return out;
  const auto [lo_f, hi_f] = mesh.local_bounds();
  const Eigen::Vector3d lo = lo_f.cast<double>(), ext = (hi_f - lo_f).cast<double>();
  // Occupancy grid of cell size c = distance (coarser if the grid would pass 2^26 cells).
  double c = distance;
  auto dims_for = [&](double cell) {
    return Eigen::Vector3i(int(ext.x() / cell) + 1, int(ext.y() / cell) + 1, int(ext.z() / cell) + 1);
  };
  while (double(dims_for(c).x()) * dims_for(c).y() * dims_for(c).z() > double(1 << 26)) c *= 1.25;
  const Eigen::Vector3i dims = dims_for(c);
  std::vector<std::uint8_t> occ(std::size_t(dims.x()) * dims.y() * dims.z(), 0);
  std::vector<Eigen::Vector3i> crossed;  // the occupied cells, in the order first marked
  auto index = [&](const Eigen::Vector3i& k) { return (std::size_t(k.z()) * dims.y() + k.y()) * dims.x() + k.x(); };
  auto cell_of = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector3i(int(std::floor((p.x() - lo.x()) / c)), int(std::floor((p.y() - lo.y()) / c)),
                           int(std::floor((p.z() - lo.z()) / c)));
  };
  auto inside = [&](const Eigen::Vector3i& k) {
    return k.x() >= 0 && k.y() >= 0 && k.z() >= 0 && k.x() < dims.x() && k.y() < dims.y() && k.z() < dims.z();
  };
  // Mark the cells the surface crosses (barycentric samples at spacing <= c / 2); area centroid.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double area = 0;
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d a = mesh.vertices[f[0]].cast<double>(), b = mesh.vertices[f[1]].cast<double>(),
                          d = mesh.vertices[f[2]].cast<double>();
    const double tri = 0.5 * (b - a).cross(d - a).norm();
    area += tri;
    centroid += tri * (a + b + d) / 3.0;
    const double longest = std::max({(b - a).norm(), (d - b).norm(), (a - d).norm()});
    const int k = std::clamp(int(std::ceil(longest / (0.5 * c))), 1, 512);
    for (int i = 0; i <= k; ++i)
      for (int j = 0; i + j <= k; ++j) {
        const Eigen::Vector3i cell = cell_of(a + (b - a) * (double(i) / k) + (d - a) * (double(j) / k));
        if (inside(cell) && !occ[index(cell)]) {
          occ[index(cell)] = 1;
          crossed.push_back(cell);
        }
      }
  }
  if (!(area > 0)) return out;
  centroid /= area;
  // An occupied cell matches when a crossed cell touches (or is) the cell of its image.
  auto matched = [&](const Eigen::Vector3d& q) {
    const Eigen::Vector3i k = cell_of(q);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const Eigen::Vector3i n = k + Eigen::Vector3i(dx, dy, dz);
          if (inside(n) && occ[index(n)]) return true;
        }
    return false;
  };
  const std::size_t total = crossed.size();
  std::size_t mx = 0, my = 0, mh = 0;
  for (const Eigen::Vector3i& k : crossed) {
    const Eigen::Vector3d d = lo + c * (k.cast<double>() + Eigen::Vector3d::Constant(0.5)) - centroid;
    mx += !matched(centroid + Eigen::Vector3d(-d.x(), d.y(), d.z()));
    my += !matched(centroid + Eigen::Vector3d(d.x(), -d.y(), d.z()));
    mh += !matched(centroid + Eigen::Vector3d(-d.x(), -d.y(), d.z()));
  }
  out.mirror_x = double(mx) / double(total);
  out.mirror_y = double(my) / double(total);
  out.half_turn_z = double(mh) / double(total);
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
