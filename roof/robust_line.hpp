// A straight line y = a + b x fitted to samples with Huber-weighted iteratively reweighted least
// squares (the eave sides of the footprint, the ridge crests).
#pragma once
#include <Eigen/Core>
#include <vector>

namespace jishou {

struct RobustLine {
  bool ok = false;      // false with fewer than `min_samples` samples or no spread in x
  double a = 0, b = 0;  // y = a + b x
  std::size_t n = 0;    // samples used
  double at(double x) const { return a + b * x; }
};

// `rounds` reweightings with Huber threshold `huber` (units of y).
RobustLine robust_line(const std::vector<Eigen::Vector2d>& xy, double huber, int rounds, std::size_t min_samples = 4);

}  // namespace jishou
