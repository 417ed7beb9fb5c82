#include "engine/scale_estimation.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace jishou {

namespace {
// The template's radius is this quantile of its points' distances to their centroid (tenths).
constexpr std::size_t kRadiusQuantileTenths = 9;
// The robust re-centring stops when fewer scan points than this lie within reach.
constexpr std::size_t kMinPointsInReach = 10;
// Floor of the template's mean distance (m) the scale divides by.
constexpr double kSmallestMeanDistance = 1e-12;

Eigen::Vector3d centroid(std::span<const Eigen::Vector3f> pts) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : pts) c += p.cast<double>();
  return pts.empty() ? c : Eigen::Vector3d(c / double(pts.size()));
}
double mean_distance(std::span<const Eigen::Vector3f> pts, const Eigen::Vector3d& c) {
  double s = 0;
  for (const auto& p : pts) s += (p.cast<double>() - c).norm();
  return pts.empty() ? 0.0 : s / double(pts.size());
}
}  // namespace

double scale_eq1(std::span<const Eigen::Vector3f> scan, std::span<const Eigen::Vector3f> templ) {
  const double dt = mean_distance(templ, centroid(templ));
  return dt > 0 ? mean_distance(scan, centroid(scan)) / dt : 0.0;
}

ScaleEstimate estimate_scale(std::span<const Eigen::Vector3f> scan, std::span<const Eigen::Vector3f> templ,
                             const ScaleSettings& s) {
  ScaleEstimate e;
  e.lo = s.prior * s.lo;
  e.hi = s.prior * s.hi;
  e.eq1 = scale_eq1(scan, templ);
  e.robust = e.eq1;
  if (scan.empty() || templ.empty()) {
    e.initial = s.prior;
    e.centre = centroid(scan);
    return e;
  }
  const Eigen::Vector3d ct = centroid(templ);
  double rt = 0;  // template radius: the 90th percentile of distances to its centroid
  {
    std::vector<double> d;
    d.reserve(templ.size());
    for (const auto& p : templ) d.push_back((p.cast<double>() - ct).norm());
    std::nth_element(d.begin(), d.begin() + std::ptrdiff_t(d.size() * kRadiusQuantileTenths / 10), d.end());
    rt = d[d.size() * kRadiusQuantileTenths / 10];
  }
  // Like with like: the template's mean distance over its points within the same reach.
  double mt = 0;
  {
    std::size_t m = 0;
    for (const auto& p : templ)
      if (const double d = (p.cast<double>() - ct).norm(); d <= rt) {
        mt += d;
        ++m;
      }
    mt /= double(std::max<std::size_t>(1, m));
  }
  // Robust centre: start at the per-axis median (insensitive to the roof on one side), then
  // re-centre on the points within reach and recompute Eq. 1 on them.
  std::vector<float> xs(scan.size()), ys(scan.size()), zs(scan.size());
  for (std::size_t i = 0; i < scan.size(); ++i) {
    xs[i] = scan[i].x();
    ys[i] = scan[i].y();
    zs[i] = scan[i].z();
  }
  const auto median = [](std::vector<float>& v) {
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
    return double(v[v.size() / 2]);
  };
  Eigen::Vector3d c(median(xs), median(ys), median(zs));
  double scale = s.prior;
  std::vector<Eigen::Vector3f> near;
  for (int round = 0; round < std::max(1, s.robust_rounds); ++round) {
    const double reach = scale * rt;
    near.clear();
    for (const auto& p : scan)
      if ((p.cast<double>() - c).norm() <= reach) near.push_back(p);
    if (near.size() < kMinPointsInReach) break;
    c = centroid(near);
    scale = std::clamp(mean_distance(near, c) / std::max(mt, kSmallestMeanDistance), e.lo, e.hi);
  }
  e.robust = scale;
  e.centre = c;
  e.initial = std::clamp(e.robust, e.lo, e.hi);
  return e;
}

}  // namespace jishou
