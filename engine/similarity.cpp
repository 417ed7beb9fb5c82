#include "engine/similarity.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace jishou {

Eigen::Matrix4d Similarity::matrix() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = linear();
  T.topRightCorner<3, 1>() = t;
  return T;
}

Similarity Similarity::from_rotation_scale(const Eigen::Matrix3d& R, double scale, const Eigen::Vector3d& t) {
  Similarity S;
  S.R = R;
  S.s = Eigen::Vector3d::Constant(scale);
  S.t = t;
  return S;
}

Similarity umeyama(std::span<const Eigen::Vector3d> p, std::span<const Eigen::Vector3d> q,
                   std::span<const double> weights) {
  const std::size_t n = std::min(p.size(), q.size());
  Similarity out;
  out.s.setZero();
  if (n == 0) return out;
  double wsum = 0;
  Eigen::Vector3d mp = Eigen::Vector3d::Zero(), mq = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    wsum += w;
    mp += w * p[i];
    mq += w * q[i];
  }
  if (wsum <= 0) return out;
  mp /= wsum;
  mq /= wsum;
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  double var_p = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    const Eigen::Vector3d a = p[i] - mp, b = q[i] - mq;
    C += w * b * a.transpose();
    var_p += w * a.squaredNorm();
  }
  C /= wsum;
  var_p /= wsum;
  if (var_p <= 0) return out;
  out.R = nearest_rotation(C);
  const double c = (out.R.transpose() * C).trace() / var_p;  // = Σ d_i σ_i / var_p
  out.s = Eigen::Vector3d::Constant(c);
  out.t = mq - c * out.R * mp;
  return out;
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d d = Eigen::Vector3d::Ones();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) d(2) = -1;
  return svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
}

double rotation_angle_deg(const Eigen::Matrix3d& Ra, const Eigen::Matrix3d& Rb) {
  const double c = std::clamp(((Ra * Rb.transpose()).trace() - 1.0) * 0.5, -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

}  // namespace jishou
