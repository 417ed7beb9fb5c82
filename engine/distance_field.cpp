#include "engine/distance_field.hpp"

#include <fmt/format.h>
#include <oneapi/tbb/combinable.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "engine/kdtree.hpp"
#include "library/error.hpp"

namespace jishou {

DistanceField::DistanceField(const KdTree& tree, const DistanceFieldSettings& s) {
  if (tree.empty()) throw UsageError("distance field: the scan has no points");
  if (!(std::isfinite(s.cap) && s.cap > 0) || !(std::isfinite(s.max_error) && s.max_error > 0) || s.max_nodes < 8)
    throw UsageError(fmt::format("distance field: cap {} and max_error {} must be finite and > 0, max_nodes >= 8",
                                 s.cap, s.max_error));
  const auto& pts = tree.points();
  Eigen::Vector3d lo = pts[0].cast<double>(), hi = lo;
  for (const auto& p : pts) {
    lo = lo.cwiseMin(p.cast<double>());
    hi = hi.cwiseMax(p.cast<double>());
  }
  double h = 2.0 * s.max_error / std::sqrt(3.0);
  Eigen::Vector3i n;
  for (;;) {
    // Margin ≥ cap on every side (one extra cell absorbs the float rounding of positions).
    const double margin = s.cap + h;
    double total = 1;
    for (int a = 0; a < 3; ++a) {
      n(a) = int(std::ceil((hi(a) - lo(a) + 2 * margin) / h)) + 1;
      total *= double(n(a));
    }
    if (total <= double(s.max_nodes)) {
      origin_ = (lo - Eigen::Vector3d::Constant(margin)).cast<float>();
      break;
    }
    h *= std::cbrt(total / double(s.max_nodes)) * 1.001;
  }
  dims_ = n;
  cell_ = float(h);
  inv_cell_ = 1.0f / cell_;
  cap_ = float(s.cap);
  const std::size_t nx = std::size_t(n.x()), ny = std::size_t(n.y()), nz = std::size_t(n.z());
  values_.assign(nx * ny * nz, cap_);
  // Blocks of B³ nodes: one query at the block centre proves the whole block capped when the
  // centre is farther than cap + the block's half-diagonal from the scan (1-Lipschitz distance).
  constexpr int B = 8;
  const int bx = (n.x() + B - 1) / B, by = (n.y() + B - 1) / B, bz = (n.z() + B - 1) / B;
  const auto node = [&](std::size_t i, std::size_t j, std::size_t k) {
    return Eigen::Vector3f(origin_.x() + float(double(i) * h), origin_.y() + float(double(j) * h),
                           origin_.z() + float(double(k) * h));
  };
  tbb::combinable<std::size_t> queries([] { return std::size_t(0); });
  tbb::parallel_for(tbb::blocked_range<int>(0, bx * by * bz, 4), [&](const auto& r) {
    std::size_t& q = queries.local();
    for (int b = r.begin(); b != r.end(); ++b) {
      const int cx = b % bx, cy = (b / bx) % by, cz = b / (bx * by);
      const std::size_t x0 = std::size_t(cx * B), y0 = std::size_t(cy * B), z0 = std::size_t(cz * B);
      const std::size_t x1 = std::min(nx, x0 + B), y1 = std::min(ny, y0 + B), z1 = std::min(nz, z0 + B);
      const Eigen::Vector3d a = node(x0, y0, z0).cast<double>(), c = node(x1 - 1, y1 - 1, z1 - 1).cast<double>();
      const double half_diag = 0.5 * (c - a).norm() + 1e-6 * (1 + a.cwiseAbs().maxCoeff());
      // Bounded searches (a far query stops early): nothing within the bound means capped.
      const auto [ci, cd2] = tree.nearest_within((0.5 * (a + c)).cast<float>(), float(s.cap + half_diag));
      ++q;
      if (ci == std::numeric_limits<std::uint32_t>::max() || std::sqrt(double(cd2)) - half_diag >= s.cap) continue;  // whole block is capped
      for (std::size_t k = z0; k < z1; ++k)
        for (std::size_t j = y0; j < y1; ++j)
          for (std::size_t i = x0; i < x1; ++i) {
            const float d2 = tree.nearest_within(node(i, j, k), cap_).second;  // +inf beyond the cap
            values_[(k * ny + j) * nx + i] = std::min(float(std::sqrt(double(d2))), cap_);
          }
      q += (x1 - x0) * (y1 - y0) * (z1 - z0);
    }
  });
  kd_queries_ = queries.combine([](std::size_t x, std::size_t y) { return x + y; });
}

float DistanceField::lookup(const Eigen::Vector3f& q) const {
  const float gx = (q.x() - origin_.x()) * inv_cell_;
  const float gy = (q.y() - origin_.y()) * inv_cell_;
  const float gz = (q.z() - origin_.z()) * inv_cell_;
  const int nx = dims_.x(), ny = dims_.y(), nz = dims_.z();
  if (!(gx >= 0.0f && gy >= 0.0f && gz >= 0.0f && gx <= float(nx - 1) && gy <= float(ny - 1) && gz <= float(nz - 1)))
    return cap_;
  const int ix = std::min(int(gx), nx - 2), iy = std::min(int(gy), ny - 2), iz = std::min(int(gz), nz - 2);
  const float fx = gx - float(ix), fy = gy - float(iy), fz = gz - float(iz);
  const std::size_t sx = 1, sy = std::size_t(nx), sz = std::size_t(nx) * std::size_t(ny);
  const std::size_t b = std::size_t(iz) * sz + std::size_t(iy) * sy + std::size_t(ix);
  const float* f = values_.data();
  const float c00 = f[b] * (1.0f - fx) + f[b + sx] * fx;
  const float c10 = f[b + sy] * (1.0f - fx) + f[b + sy + sx] * fx;
  const float c01 = f[b + sz] * (1.0f - fx) + f[b + sz + sx] * fx;
  const float c11 = f[b + sz + sy] * (1.0f - fx) + f[b + sz + sy + sx] * fx;
  const float c0 = c00 * (1.0f - fy) + c10 * fy;
  const float c1 = c01 * (1.0f - fy) + c11 * fy;
  return std::min(c0 * (1.0f - fz) + c1 * fz, cap_);
}

}  // namespace jishou
