// The fitted roof's height field as triangles.
#include "roof/roof_mesh.hpp"

#include <cmath>

namespace jishou {

Mesh roof_body_mesh(const RoofModel& m, const Eigen::Vector3d& origin, double step) {
  Mesh out;
  out.origin = origin;
  const double X = std::max(m.half_length, m.lower_half_length), Y = std::max(m.half_depth, m.lower_half_depth);
  const int nu = std::max(1, int(std::ceil(2 * X / step))), nv = std::max(1, int(std::ceil(2 * Y / step)));
  std::vector<std::int64_t> index(std::size_t(nu + 1) * std::size_t(nv + 1), -1);
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) {
      // Grid nodes on the rectangle edges exactly, pulled in by a hair so they lie on the roof.
      const double u = std::clamp(-X + 2 * X * i / nu, -X + 1e-6, X - 1e-6), v = std::clamp(-Y + 2 * Y * j / nv, -Y + 1e-6, Y - 1e-6);
      const double h = m.height(u, v);
      if (!std::isfinite(h)) continue;
      index[std::size_t(j) * std::size_t(nu + 1) + std::size_t(i)] = std::int64_t(out.vertices.size());
      out.vertices.push_back((m.to_survey(Eigen::Vector3d(u, v, h)) - origin).cast<float>());
    }
  auto at = [&](int i, int j) { return index[std::size_t(j) * std::size_t(nu + 1) + std::size_t(i)]; };
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const std::int64_t a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
      if (a < 0 || b < 0 || c < 0 || d < 0) continue;
      out.faces.push_back({std::uint32_t(a), std::uint32_t(b), std::uint32_t(c)});
      out.faces.push_back({std::uint32_t(a), std::uint32_t(c), std::uint32_t(d)});
    }
  return out;
}

}  // namespace jishou
