// Similarity with per-axis scale, the seed's model: x_world = R · diag(s) · x_template + t.
// R is a proper rotation, s > 0 scales along the template axes (before R), t in world units.
#pragma once
#include <Eigen/Core>
#include <span>

namespace jishou {

struct Similarity {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d s = Eigen::Vector3d::Ones();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  Eigen::Matrix3d linear() const { return R * s.asDiagonal(); }
  // 4x4 homogeneous [[R·diag(s), t], [0 0 0 1]].
  Eigen::Matrix4d matrix() const;
  Eigen::Vector3d apply(const Eigen::Vector3d& x) const { return R * s.cwiseProduct(x) + t; }
  Eigen::Vector3f applyf(const Eigen::Vector3f& x) const { return (R * s.cwiseProduct(x.cast<double>()) + t).cast<float>(); }
  // Inverse map world → template: diag(1/s) · Rᵀ · (x − t).
  Eigen::Vector3d apply_inverse(const Eigen::Vector3d& x) const { return (R.transpose() * (x - t)).cwiseQuotient(s); }
  // Isotropic similarity from a rotation, one scale and a translation.
  static Similarity from_rotation_scale(const Eigen::Matrix3d& R, double scale, const Eigen::Vector3d& t);
};

// Closed-form similarity with one isotropic scale (Umeyama 1991) from pairs p_i → q_i minimising
// Σ w_i |c·R·p_i + t − q_i|². Degenerate input (no spread) gives s = 0 (callers check).
// `weights` empty means all 1.
Similarity umeyama(std::span<const Eigen::Vector3d> p, std::span<const Eigen::Vector3d> q,
                   std::span<const double> weights = {});

// The proper rotation maximising tr(Rᵀ M) (Kabsch: SVD with the sign of the last axis fixed).
Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& M);

// Angle of the rotation R_a · R_bᵀ in degrees.
double rotation_angle_deg(const Eigen::Matrix3d& Ra, const Eigen::Matrix3d& Rb);

}  // namespace jishou
