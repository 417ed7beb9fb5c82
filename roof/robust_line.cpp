// Huber-IRLS straight line.
#include "roof/robust_line.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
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

}  // namespace jishou
