#include "engine/scaling_icp.hpp"

#include <oneapi/tbb/parallel_for.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "engine/nearest_index.hpp"

namespace jishou {

namespace {
// Floor of the moment sums the scale step divides by (a zero-extent axis keeps a finite scale).
constexpr double kMomentFloor = 1e-300;
// The alternation of rotation and scale has converged when no scale changes by more than this
// relative amount.
constexpr double kScaleConvergence = 1e-12;
// Added to the largest diagonal before the ridge is applied (an all-zero system stays solvable).
constexpr double kRidgeFloor = 1e-30;
// Floor of the template size (m) the translation change is measured against.
constexpr double kSmallestTemplateSize = 1e-9;
}  // namespace

Eigen::Matrix3d upright_rotation(const Eigen::Matrix3d& M, const Eigen::Vector3d& up) {
  // R = Rz(θ)·R0 with R0 standing `up` on +z: tr(Rᵀ M) = tr(Rz(θ)ᵀ M R0ᵀ) is largest at
  // θ = atan2(N10 − N01, N00 + N11), N = M R0ᵀ.
  const Eigen::Matrix3d R0 = Eigen::Quaterniond::FromTwoVectors(up.normalized(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d N = M * R0.transpose();
  const double theta = std::atan2(N(1, 0) - N(0, 1), N(0, 0) + N(1, 1));
  return Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R0;
}

Similarity solve_scaled_pairs(std::span<const Eigen::Vector3d> p, std::span<const Eigen::Vector3d> q,
                              std::span<const double> w, const Similarity& init,
                              const ScalingIcpSettings& settings) {
  const std::size_t n = std::min(p.size(), q.size());
  Similarity T = init;
  if (n < 3) return T;
  double wsum = 0;
  Eigen::Vector3d mp = Eigen::Vector3d::Zero(), mq = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const double wi = w.empty() ? 1.0 : w[i];
    wsum += wi;
    mp += wi * p[i];
    mq += wi * q[i];
  }
  if (wsum <= 0) return T;
  mp /= wsum;
  mq /= wsum;
  // Second moments: everything the alternation needs, so each inner step is O(1).
  Eigen::Matrix3d Cqa = Eigen::Matrix3d::Zero();  // Σ w b aᵀ
  Eigen::Vector3d aa = Eigen::Vector3d::Zero();   // Σ w a_j²
  for (std::size_t i = 0; i < n; ++i) {
    const double wi = w.empty() ? 1.0 : w[i];
    const Eigen::Vector3d a = p[i] - mp, b = q[i] - mq;
    Cqa += wi * b * a.transpose();
    aa += wi * a.cwiseProduct(a);
  }
  Eigen::Vector3d s = T.s.cwiseMax(settings.scale_lo).cwiseMin(settings.scale_hi);
  Eigen::Matrix3d R = T.R;
  for (int it = 0; it < std::max(1, settings.inner_iterations); ++it) {
    // R-step: maximise tr(Rᵀ Σ b (S a)ᵀ) = tr(Rᵀ Cqa S).
    R = settings.upright_axis ? upright_rotation(Cqa * s.asDiagonal(), *settings.upright_axis)
                              : nearest_rotation(Cqa * s.asDiagonal());
    // S-step: with c = Rᵀ b, s_j = Σ a_j c_j / Σ a_j², i.e. diag(Rᵀ Cqa) / aa, clamped (separable, convex).
    const Eigen::Vector3d num = (R.transpose() * Cqa).diagonal();
    Eigen::Vector3d s_new;
    if (settings.isotropic) {
      const double c = num.sum() / std::max(aa.sum(), kMomentFloor);
      s_new = Eigen::Vector3d::Constant(c);
    } else {
      s_new = num.cwiseQuotient(aa.cwiseMax(kMomentFloor));
    }
    s_new = s_new.cwiseMax(settings.scale_lo).cwiseMin(settings.scale_hi);
    const double ds = ((s_new - s).cwiseAbs().cwiseQuotient(s)).maxCoeff();
    s = s_new;
    if (ds < kScaleConvergence) break;
  }
  T.R = R;
  T.s = s;
  T.t = mq - R * s.cwiseProduct(mp);
  return T;
}

namespace {

// Ridge added to the point-to-plane normal equations, relative to their largest diagonal entry.
constexpr double kNormalEquationRidge = 1e-9;
// One Gauss–Newton step of point-to-plane ICP with one isotropic scale: residual
// r = n'·(c·R·p + t − q) with n' = R·n_p, linearised in (ω, τ, σ) for R ← (I + [ω]×)R,
// t ← t + τ, c ← c(1 + σ); the scale is clamped to the bounds.
Similarity point_to_plane_step(const std::vector<Eigen::Vector3d>& P, const std::vector<Eigen::Vector3d>& Q,
                               const std::vector<std::uint32_t>& Pidx, std::span<const Eigen::Vector3f> normals,
                               const Similarity& T, const ScalingIcpSettings& settings) {
  const double c = T.s.mean();
  Eigen::Matrix<double, 7, 7> A = Eigen::Matrix<double, 7, 7>::Zero();
  Eigen::Matrix<double, 7, 1> b = Eigen::Matrix<double, 7, 1>::Zero();
  for (std::size_t i = 0; i < P.size(); ++i) {
    const Eigen::Vector3d x = c * (T.R * P[i]);
    const Eigen::Vector3d n = T.R * normals[Pidx[i]].cast<double>();
    Eigen::Matrix<double, 7, 1> J;
    J.head<3>() = x.cross(n);
    J.segment<3>(3) = n;
    J(6) = n.dot(x);
    const double r = n.dot(x + T.t - Q[i]);
    A += J * J.transpose();
    b -= J * r;
  }
  A.diagonal().array() += kNormalEquationRidge * (A.diagonal().maxCoeff() + kRidgeFloor);
  if (settings.upright_axis)  // only a turn about z: ω_x = ω_y = 0
    for (int k = 0; k < 2; ++k) {
      A.row(k).setZero();
      A.col(k).setZero();
      A(k, k) = 1;
      b(k) = 0;
    }
  const Eigen::Matrix<double, 7, 1> d = A.ldlt().solve(b);
  Similarity N = T;
  if (!d.allFinite()) return N;
  const Eigen::Vector3d w = d.head<3>();
  const double angle = w.norm();
  const Eigen::Matrix3d dR = angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
  N.R = dR * T.R;
  const double c_new = std::clamp(c * (1 + d(6)), settings.scale_lo.maxCoeff(), settings.scale_hi.minCoeff());
  N.s = Eigen::Vector3d::Constant(c_new);
  // The linearisation moves points about the origin: x' = (1+σ)(I+[ω]×)x + t + τ.
  N.t = T.t + d.segment<3>(3);
  return N;
}
}  // namespace

// The cut-off has settled when it shrank by less than 0.1 % in an iteration.
constexpr double kCutoffSettled = 0.999;

ScalingIcpResult scaling_icp(const NearestIndex& templ_index, std::span<const Eigen::Vector3f> scan,
                             const Similarity& init, const ScalingIcpSettings& settings,
                             const NearestIndex* scan_index, std::span<const Eigen::Vector3f> templ_normals) {
  const bool p2pl = settings.point_to_plane && templ_normals.size() == templ_index.size();
  std::vector<std::uint32_t> Pidx;  // template index of each pair (normals for point-to-plane)
  ScalingIcpResult result;
  result.T = init;
  const std::vector<Eigen::Vector3f>& templ = templ_index.points();
  const std::size_t n = scan.size();
  if (n < 3 || templ.empty()) return result;
  constexpr std::uint32_t none = VoxelGrid::none;
  std::vector<std::uint32_t> match(n);
  std::vector<float> dist(n);
  std::vector<Eigen::Vector3d> P, Q;
  P.reserve(n);
  Q.reserve(n);
  // Reverse direction: an evenly strided subset of the template, matched into the scan.
  std::vector<std::uint32_t> rev;
  if (scan_index && settings.reverse_points > 0) {
    const std::size_t m = std::min(settings.reverse_points, templ.size());
    for (std::size_t i = 0; i < m; ++i) rev.push_back(std::uint32_t(i * templ.size() / m));
  }
  std::vector<std::uint32_t> rmatch(rev.size());
  std::vector<float> rdist(rev.size());
  double cutoff = settings.max_distance;
  Similarity T = init;
  Eigen::Vector3f lo = templ[0], hi = templ[0];
  for (const auto& v : templ) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const double scale_len = std::max(kSmallestTemplateSize, double((hi - lo).norm()));  // translation change relative to size
  // Matches both directions at pose T within `cut` (world units); unmatched pairs get +inf.
  const auto correspond = [&](const Similarity& X, double cut) {
    const Eigen::Matrix3d Rt = X.R.transpose();
    const Eigen::Vector3d inv_s = X.s.cwiseInverse();
    const Eigen::Matrix3d L = X.linear();
    const float reach_t = float(cut / X.s.minCoeff());  // template-frame reach covering world distance `cut`
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256), [&](const auto& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) {
        const Eigen::Vector3d q = scan[i].cast<double>();
        const Eigen::Vector3d pt = inv_s.cwiseProduct(Rt * (q - X.t));
        const auto [j, d2] = templ_index.nearest_within(pt.cast<float>(), reach_t);
        match[i] = j;
        dist[i] = j == none ? INFINITY : float((L * templ[j].cast<double>() + X.t - q).norm());
      }
    });
    if (!rev.empty())
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, rev.size(), 256), [&](const auto& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          const Eigen::Vector3d w = L * templ[rev[i]].cast<double>() + X.t;
          const auto [j, d2] = scan_index->nearest_within(w.cast<float>(), float(cut));
          rmatch[i] = j;
          rdist[i] = j == none ? INFINITY : std::sqrt(d2);
        }
      });
  };
  for (int iter = 0; iter < settings.max_iterations; ++iter) {
    correspond(T, cutoff);
    P.clear();
    Q.clear();
    Pidx.clear();
    double sq = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!(dist[i] <= cutoff)) continue;
      P.push_back(templ[match[i]].cast<double>());
      Pidx.push_back(match[i]);
      Q.push_back(scan[i].cast<double>());
      sq += double(dist[i]) * dist[i];
    }
    for (std::size_t i = 0; i < rev.size(); ++i) {
      if (!(rdist[i] <= cutoff)) continue;
      P.push_back(templ[rev[i]].cast<double>());
      Pidx.push_back(rev[i]);
      Q.push_back(scan[rmatch[i]].cast<double>());
      sq += double(rdist[i]) * rdist[i];
    }
    result.iterations = iter + 1;
    if (P.size() < 3) break;
    const double rms = std::sqrt(sq / double(P.size()));
    const Similarity next = p2pl ? point_to_plane_step(P, Q, Pidx, templ_normals, T, settings)
                                 : solve_scaled_pairs(P, Q, {}, T, settings);
    const double ds = ((next.s - T.s).cwiseAbs().cwiseQuotient(T.s)).maxCoeff();
    const double dr = rotation_angle_deg(next.R, T.R) * M_PI / 180.0;
    const double dt = (next.t - T.t).norm() / scale_len;
    T = next;
    result.rms = rms;
    const double next_cutoff = std::max(settings.min_distance, std::min(cutoff, settings.cutoff_rms_factor * rms));
    const bool cutoff_settled = next_cutoff >= cutoff * kCutoffSettled;
    cutoff = next_cutoff;
    if (ds < settings.scale_stop && dr < settings.scale_stop && dt < settings.scale_stop && cutoff_settled) {
      result.converged = true;
      break;
    }
  }
  // Final statistics (scan → template) at the final pose and cut-off.
  result.T = T;
  result.cutoff = cutoff;
  correspond(T, cutoff);
  double sq = 0;
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (dist[i] <= cutoff) {
      sq += double(dist[i]) * dist[i];
      ++k;
    }
  result.inliers = k;
  result.rms = k ? std::sqrt(sq / double(k)) : 0.0;
  result.inlier_ratio = double(k) / double(n);
  return result;
}

}  // namespace jishou
