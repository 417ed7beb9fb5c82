// Synthetic scenes for the kernel tests and benchmarks: points on a sphere, a box and a
// cylinder (an object-like shape with curved and flat parts), deterministic for a seed.
#pragma once
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include "engine/features.hpp"
#include "engine/kdtree.hpp"
#include "library/random.hpp"

namespace jishou::test {

// n points about 1 m across, with Gaussian noise of `noise` m.
inline std::vector<Eigen::Vector3f> synthetic_shape(std::size_t n, std::uint64_t seed, double noise = 0.001) {
  std::vector<Eigen::Vector3f> pts(n);
  for (std::size_t i = 0; i < n; ++i) {
    CounterRng r(seed, i);
    const double u = r.uniform(), v = r.uniform(), which = r.uniform();
    Eigen::Vector3d p;
    if (which < 0.4) {  // sphere r = 0.3 at (0, 0, 0.5)
      const double z = 2 * u - 1, a = 2 * std::numbers::pi * v, s = std::sqrt(1 - z * z);
      p = Eigen::Vector3d(0.3 * s * std::cos(a), 0.3 * s * std::sin(a), 0.5 + 0.3 * z);
    } else if (which < 0.75) {  // box 0.8 × 0.6 × 0.2, faces chosen by area share
      const double face = r.uniform();
      if (face < 0.6)
        p = Eigen::Vector3d(-0.4 + 0.8 * u, -0.3 + 0.6 * v, face < 0.3 ? 0.0 : 0.2);
      else if (face < 0.8)
        p = Eigen::Vector3d(-0.4 + 0.8 * u, face < 0.7 ? -0.3 : 0.3, 0.2 * v);
      else
        p = Eigen::Vector3d(face < 0.9 ? -0.4 : 0.4, -0.3 + 0.6 * u, 0.2 * v);
    } else {  // cylinder r = 0.1, axis x at y = 0.45, z = 0.1
      const double a = 2 * std::numbers::pi * v;
      p = Eigen::Vector3d(-0.4 + 0.8 * u, 0.45 + 0.1 * std::cos(a), 0.1 + 0.1 * std::sin(a));
    }
    if (noise > 0) p += noise * Eigen::Vector3d(draw_zyx([&] { return r.normal(); }).data());
    pts[i] = p.cast<float>();
  }
  return pts;
}

// Points, tree and PCA normals oriented away from the centroid.
struct FeatureScene {
  std::vector<Eigen::Vector3f> points;
  KdTree tree;
  std::vector<Eigen::Vector3f> normals;
  explicit FeatureScene(std::vector<Eigen::Vector3f> p)
      : points(std::move(p)), tree(points), normals(estimate_normals(points, tree, centroid(points), {})) {}
  static Eigen::Vector3f centroid(const std::vector<Eigen::Vector3f>& p) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& x : p) c += x.cast<double>();
    return (c / double(std::max<std::size_t>(1, p.size()))).cast<float>();
  }
  std::vector<std::uint32_t> all() const {
    std::vector<std::uint32_t> q(points.size());
    for (std::size_t i = 0; i < q.size(); ++i) q[i] = std::uint32_t(i);
    return q;
  }
};

}  // namespace jishou::test
