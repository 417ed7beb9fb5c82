#include "engine/cloud.hpp"

namespace jishou {

void Cloud::set_origin(const Eigen::Vector3d& new_origin) {
  const Eigen::Vector3d delta = new_origin - origin;
  for (auto& p : points) p = (p.cast<double>() - delta).cast<float>();
  origin = new_origin;
}

void Cloud::recentre() {
  if (points.empty()) return;
  Eigen::Vector3f lo = points[0], hi = points[0];
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  set_origin(origin + 0.5 * (lo.cast<double>() + hi.cast<double>()));
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> Cloud::bounds() const {
  if (points.empty()) return {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Vector3f lo = points[0], hi = points[0];
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return {origin + lo.cast<double>(), origin + hi.cast<double>()};
}

}  // namespace jishou
