// Straight lines y = a + b x fitted to samples: Huber-weighted iteratively reweighted least
// squares (the eave sides of the footprint, the ridge crests), and the line under a share of the
// samples (the crest of a ridge solid that carries a dense row).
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

// The quantile line: the share `tau` (0..1) of the samples lies under it, slopes searched in
// [−max_slope, max_slope] by `slope_step` (the pinball loss's least, lowest slope first on ties).
RobustLine quantile_line(const std::vector<Eigen::Vector2d>& xy, double tau, double max_slope, double slope_step,
                         std::size_t min_samples = 4);

}  // namespace jishou
