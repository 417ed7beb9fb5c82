// Huber-IRLS and quantile straight lines.
#include "roof/robust_line.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace jishou {

RobustLine robust_line(const std::vector<Eigen::Vector2d>& s, double huber, int rounds, std::size_t min_samples) {
  RobustLine L;
  if (s.size() < min_samples) return L;
  std::vector<double> w(s.size(), 1.0);
  for (int it = 0; it < rounds; ++it) {
    Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
    Eigen::Vector2d y = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < s.size(); ++i) {
      const Eigen::Vector2d x(1.0, s[i].x());
      A += w[i] * x * x.transpose();
      y += w[i] * x * s[i].y();
    }
    if (std::abs(A.determinant()) < 1e-12) return RobustLine{};
    const Eigen::Vector2d sol = A.ldlt().solve(y);
    L.a = sol(0), L.b = sol(1);
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double r = std::abs(s[i].y() - L.at(s[i].x()));
      w[i] = r > huber ? huber / r : 1.0;
    }
  }
  L.ok = true;
  L.n = s.size();
  return L;
}

namespace {

// The pinball loss of residuals r about a: tau·(r − a) above, (1 − tau)·(a − r) below.
double pinball(const std::vector<double>& r, double a, double tau) {
  double loss = 0;
  for (double x : r) loss += x >= a ? tau * (x - a) : (1 - tau) * (a - x);
  return loss;
}

}  // namespace

RobustLine quantile_line(const std::vector<Eigen::Vector2d>& s, double tau, double max_slope, double slope_step,
                         std::size_t min_samples) {
  RobustLine L;
  if (s.size() < min_samples || !(tau > 0 && tau < 1) || !(slope_step > 0) || !(max_slope >= 0)) return L;
  const auto steps = int(std::floor(max_slope / slope_step + 1e-9));
  double best = INFINITY;
  std::vector<double> r(s.size()), sorted;
  for (int k = -steps; k <= steps; ++k) {
    const double b = k * slope_step;
    for (std::size_t i = 0; i < s.size(); ++i) r[i] = s[i].y() - b * s[i].x();
    sorted = r;
    // For a given slope the pinball loss is least at the tau-quantile of the residuals.
    const auto q = std::size_t(std::clamp(std::ceil(tau * double(s.size())) - 1, 0.0, double(s.size() - 1)));
    std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(q), sorted.end());
    const double a = sorted[q], loss = pinball(r, a, tau);
    if (loss < best) best = loss, L.a = a, L.b = b;
  }
  L.ok = true;
  L.n = s.size();
  return L;
}

}  // namespace jishou
