// Scene-mesh pieces of a synthetic building (see scene_mesh.hpp).
#include "synth/scene_mesh.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace jishou::synth_detail {
using Eigen::Vector3d;

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kConvexTolerance = 1e-9;  // sine of the turn a convex corner may take the wrong way (rounding)

// A triangle split into k×k sub-triangles (edges ≤ max_edge), each vertex displaced along the
// plane normal by a sinusoid across `tile_dir` (rows of cover tiles).
void add_tiled_triangle(SceneMesh& s, const Vector3d& a, const Vector3d& b, const Vector3d& c, const Vector3d& tile_dir,
                        double amplitude, double period, double max_edge = 0.25) {
  const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
  const int k = std::max(1, int(std::ceil(longest / max_edge)));
  Vector3d n = (b - a).cross(c - a);
  if (n.norm() < 1e-12) return;
  n.normalize();
  std::vector<std::uint32_t> idx;  // row i (0..k), column j (0..k-i)
  std::vector<int> row_start;
  for (int i = 0; i <= k; ++i) {
    row_start.push_back(int(idx.size()));
    for (int j = 0; j <= k - i; ++j) {
      const double u = double(i) / k, v = double(j) / k;
      Vector3d p = a + u * (b - a) + v * (c - a);
      p += n * (amplitude * std::sin(2 * kPi * p.dot(tile_dir) / period));
      idx.push_back(s.add_vertex(p));
    }
  }
  auto at = [&](int i, int j) { return idx[std::size_t(row_start[std::size_t(i)] + j)]; };
  for (int i = 0; i < k; ++i)
    for (int j = 0; j < k - i; ++j) {
      s.tri(at(i, j), at(i + 1, j), at(i, j + 1));
      if (j + 1 < k - i) s.tri(at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
    }
}

Vector3d uniform_in_ball(CounterRng& rng) {
  for (;;) {
    const Vector3d v(draw_zyx([&] { return 2 * rng.uniform() - 1; }).data());
    if (v.squaredNorm() <= 1) return v;
  }
}

// A small random triangle (a leaf or a blade) of size `size` at c.
void add_leaf(SceneMesh& s, const Vector3d& c, double size, CounterRng& rng) {
  const Vector3d u = uniform_in_ball(rng).normalized() * size, v = uniform_in_ball(rng).normalized() * size;
  const std::uint32_t a = s.add_vertex(c), b = s.add_vertex(c + u), d = s.add_vertex(c + v);
  s.tri(a, b, d);
}
}  // namespace

std::uint32_t SceneMesh::add_vertex(const Vector3d& p) {
  mesh.vertices.push_back(p.cast<float>());
  return std::uint32_t(mesh.vertices.size() - 1);
}

void add_slope(SceneMesh& s, const std::vector<Vector3d>& poly, double amplitude, double period) {
  Vector3d n = Vector3d::Zero();
  for (std::size_t i = 1; i + 1 < poly.size(); ++i) n += (poly[i] - poly[0]).cross(poly[i + 1] - poly[0]);
  // A fan covers a polygon only when it is convex: a reflex corner would lay a triangle outside it.
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Vector3d& a = poly[i];
    const Vector3d& b = poly[(i + 1) % poly.size()];
    const Vector3d& c = poly[(i + 2) % poly.size()];
    if ((b - a).cross(c - b).dot(n) < -kConvexTolerance * (b - a).norm() * (c - b).norm() * n.norm())
      throw std::logic_error(fmt::format("synth: slope polygon of {} corners is not convex at corner {}", poly.size(), (i + 1) % poly.size()));
  }
  Vector3d across = Vector3d::UnitZ().cross(n);  // horizontal, along the eave
  if (across.norm() < 1e-9) across = Vector3d::UnitX();
  across.normalize();
  for (std::size_t i = 1; i + 1 < poly.size(); ++i)
    add_tiled_triangle(s, poly[0], poly[i], poly[i + 1], across, amplitude, period);
}

void add_box(SceneMesh& s, const Eigen::Matrix3d& R, const Vector3d& t, const Vector3d& lo, const Vector3d& hi) {
  std::uint32_t v[8];
  for (int i = 0; i < 8; ++i)
    v[i] = s.add_vertex(R * Vector3d((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z()) + t);
  const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (const auto& q : f) s.tri(v[q[0]], v[q[1]], v[q[2]]);
}

void add_ridge_solid(SceneMesh& s, const Vector3d& a, const Vector3d& b, const Vector3d& up, double width,
                     double below, double height, double segment) {
  const double len = (b - a).norm();
  if (len < 1e-9) return;
  const Vector3d d = (b - a) / len, y = up.cross(d);
  Eigen::Matrix3d R;
  R << d, y, up;
  const int n = std::max(1, int(std::ceil(len / segment)));
  for (int k = 0; k < n; ++k) {
    const double s0 = len * k / n, s1 = len * (k + 1) / n;
    add_box(s, R, a, Vector3d(s0, -width / 2, -below), Vector3d(s1, width / 2, height));
  }
}

void add_mesh(SceneMesh& s, const Mesh& m, const Eigen::Matrix4d& T) {
  const auto base = std::uint32_t(s.mesh.vertices.size());
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    s.mesh.vertices.push_back((T.topLeftCorner<3, 3>() * m.vertex(i) + T.topRightCorner<3, 1>()).cast<float>());
  for (const auto& f : m.faces) s.mesh.faces.push_back({base + f[0], base + f[1], base + f[2]});
}

void add_tree(SceneMesh& s, const Vector3d& foot, double height, double crown_radius, CounterRng& rng) {
  const double trunk = 0.12 + 0.1 * rng.uniform();
  add_box(s, Eigen::Matrix3d::Identity(), foot, Vector3d(-trunk, -trunk, 0), Vector3d(trunk, trunk, height - crown_radius));
  const Vector3d centre = foot + Vector3d(0, 0, height - crown_radius);
  const Vector3d radii(crown_radius, crown_radius * (0.8 + 0.4 * rng.uniform()), crown_radius * 0.8);
  const int leaves = int(900 * crown_radius * crown_radius);  // about 70 leaves per m² of crown section
  for (int i = 0; i < leaves; ++i) add_leaf(s, centre + uniform_in_ball(rng).cwiseProduct(radii), 0.12, rng);
}

void add_tuft(SceneMesh& s, const Vector3d& base, double radius, CounterRng& rng) {
  const int blades = int(400 * radius * radius) + 8;
  for (int i = 0; i < blades; ++i) {
    Vector3d p = uniform_in_ball(rng) * radius;
    p.z() = std::abs(p.z()) * 0.8;
    add_leaf(s, base + p, 0.05, rng);
  }
}

}  // namespace jishou::synth_detail
