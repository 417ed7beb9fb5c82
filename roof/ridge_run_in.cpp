#include "roof/ridge_run_in.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "engine/kdtree.hpp"
#include "library/error.hpp"

namespace jishou {

namespace {

// How far from local point p (inside the plan box [lo, hi]) a ray along plan direction u leaves it.
double exit_distance(const Eigen::Vector3f& p, const Eigen::Vector2d& u, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  double t = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 2; ++k) {
    if (u(k) > 0) t = std::min(t, (hi(k) - p(k)) / u(k));
    if (u(k) < 0) t = std::min(t, (lo(k) - p(k)) / u(k));
  }
  return std::max(0.0, t);
}

}  // namespace

RidgeRunIn find_ridge_run_in(const Cloud& crop, const Cloud& around, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                             double reach_m, const RidgeRunInSettings& st) {
  if (crop.origin != around.origin) throw UsageError("find_ridge_run_in: the crop and the cloud around it differ in origin");
  RidgeRunIn out;
  out.on_ridge.assign(crop.size(), false);
  if (crop.empty() || around.empty() || st.directions < 1) return out;
  const KdTree tree(around.points);
  const Eigen::Vector3d llo = lo - crop.origin, lhi = hi - crop.origin;
  const float reach = float(reach_m);
  std::vector<bool> best;
  std::size_t best_count = 0;
  for (int k = 0; k < st.directions; ++k) {
    const double a = 2 * M_PI * k / st.directions;
    const Eigen::Vector2d u(std::cos(a), std::sin(a));
    std::vector<bool> on(crop.size(), false);
    std::size_t count = 0;
    for (std::size_t i = 0; i < crop.size(); ++i) {
      const Eigen::Vector3f& p = crop.points[i];
      const double t = exit_distance(p, u, llo, lhi);
      auto repeated = [&](double d) {
        const Eigen::Vector3f q = p + Eigen::Vector3f(float(u.x() * (t + d)), float(u.y() * (t + d)), 0.0f);
        return std::isfinite(tree.nearest_within(q, reach).second);
      };
      if (repeated(st.near_probe_m) && repeated(st.far_probe_m)) on[i] = true, ++count;
    }
    if (count > best_count) best_count = count, best = std::move(on), out.direction = Eigen::Vector3d(u.x(), u.y(), 0);
  }
  if (best_count < st.min_points || double(best_count) < st.min_share * double(crop.size())) {
    out.direction.reset();
    return out;
  }
  out.on_ridge = std::move(best);
  out.count = best_count;
  return out;
}

Cloud without_ridge(const Cloud& crop, const RidgeRunIn& ridge) {
  Cloud out;
  out.origin = crop.origin;
  for (std::size_t i = 0; i < crop.size(); ++i)
    if (i >= ridge.on_ridge.size() || !ridge.on_ridge[i]) out.points.push_back(crop.points[i]);
  return out;
}

}  // namespace jishou
