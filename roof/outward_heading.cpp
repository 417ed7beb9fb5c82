// The heading out of the roof at a component (see outward_heading.hpp).
#include "roof/outward_heading.hpp"

#include <cmath>

namespace jishou {

std::optional<Eigen::Vector3d> outward_heading(const Cloud& cloud, const Eigen::Vector3d& centre, const OutwardSettings& st) {
  const Eigen::Vector3d c = centre - cloud.origin;  // local: millimetres kept in double
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  std::size_t n = 0;
  for (const auto& q : cloud.points) {  // index order: the same sum at any thread count
    const Eigen::Vector3d d = q.cast<double>() - c;
    if (d.z() < -st.below_m || d.z() > st.above_m) continue;
    const double r = d.head<2>().norm();
    if (r < st.inner_m || r > st.outer_m) continue;
    sum += d.head<2>() / r;
    ++n;
  }
  if (n < st.min_points) return std::nullopt;
  const Eigen::Vector2d mean = sum / double(n);
  if (mean.norm() < st.min_resultant) return std::nullopt;
  const Eigen::Vector2d out = -mean.normalized();
  return Eigen::Vector3d(out.x(), out.y(), 0.0);
}

}  // namespace jishou
