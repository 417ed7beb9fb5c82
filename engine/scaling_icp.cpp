#include "engine/scaling_icp.hpp"

#include <oneapi/tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <vector>

#include "engine/kdtree.hpp"

namespace jishou {

namespace {
Eigen::Matrix3d best_rotation(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d d = Eigen::Vector3d::Ones();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) d(2) = -1;
  return svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
}
}  // namespace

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
    R = best_rotation(Cqa * s.asDiagonal());
    // S-step: with c = Rᵀ b, s_j = Σ a_j c_j / Σ a_j², i.e. diag(Rᵀ Cqa) / aa, clamped (separable, convex).
    const Eigen::Vector3d num = (R.transpose() * Cqa).diagonal();
    Eigen::Vector3d s_new;
    if (settings.isotropic) {
      const double c = num.sum() / std::max(aa.sum(), 1e-300);
      s_new = Eigen::Vector3d::Constant(c);
    } else {
      s_new = num.cwiseQuotient(aa.cwiseMax(1e-300));
    }
    s_new = s_new.cwiseMax(settings.scale_lo).cwiseMin(settings.scale_hi);
    const double ds = ((s_new - s).cwiseAbs().cwiseQuotient(s)).maxCoeff();
    s = s_new;
    if (ds < 1e-12) break;
  }
  T.R = R;
  T.s = s;
  T.t = mq - R * s.cwiseProduct(mp);
  return T;
}

ScalingIcpResult scaling_icp(std::span<const Eigen::Vector3f> templ, const KdTree& templ_tree,
                             std::span<const Eigen::Vector3f> scan, const Similarity& init,
                             const ScalingIcpSettings& settings, const KdTree* scan_tree) {
  ScalingIcpResult result;
  result.T = init;
  const std::size_t n = scan.size();
  if (n < 3 || templ.empty()) return result;
  std::vector<std::uint32_t> match(n);
  std::vector<float> dist(n);
  std::vector<Eigen::Vector3d> P, Q;
  P.reserve(n);
  Q.reserve(n);
  // Reverse direction: an evenly strided subset of the template, matched into the scan.
  std::vector<std::uint32_t> rev;
  if (scan_tree && settings.reverse_points > 0 && !templ.empty()) {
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
  const double scale_len = std::max(1e-9, double((hi - lo).norm()));  // translation change relative to size
  for (int iter = 0; iter < settings.max_iterations; ++iter) {
    const Eigen::Matrix3d Rt = T.R.transpose();
    const Eigen::Vector3d inv_s = T.s.cwiseInverse();
    const Eigen::Matrix3d L = T.linear();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 512), [&](const auto& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) {
        const Eigen::Vector3d q = scan[i].cast<double>();
        const Eigen::Vector3d pt = inv_s.cwiseProduct(Rt * (q - T.t));
        const auto [j, d2] = templ_tree.nearest(pt.cast<float>());
        match[i] = j;
        dist[i] = float((L * templ[j].cast<double>() + T.t - q).norm());
      }
    });
    if (!rev.empty()) {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, rev.size(), 512), [&](const auto& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          const Eigen::Vector3d w = L * templ[rev[i]].cast<double>() + T.t;
          const auto [j, d2] = scan_tree->nearest(w.cast<float>());
          rmatch[i] = j;
          rdist[i] = float((scan[j].cast<double>() - w).norm());
        }
      });
    }
    P.clear();
    Q.clear();
    double sq = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (dist[i] > cutoff) continue;
      P.push_back(templ[match[i]].cast<double>());
      Q.push_back(scan[i].cast<double>());
      sq += double(dist[i]) * dist[i];
    }
    const std::size_t forward_pairs = P.size();
    for (std::size_t i = 0; i < rev.size(); ++i) {
      if (rdist[i] > cutoff) continue;
      P.push_back(templ[rev[i]].cast<double>());
      Q.push_back(scan[rmatch[i]].cast<double>());
      sq += double(rdist[i]) * rdist[i];
    }
    (void)forward_pairs;
    result.iterations = iter + 1;
    if (P.size() < 3) break;
    const double rms = std::sqrt(sq / double(P.size()));
    const Similarity next = solve_scaled_pairs(P, Q, {}, T, settings);
    const double ds = ((next.s - T.s).cwiseAbs().cwiseQuotient(T.s)).maxCoeff();
    const double dr = rotation_angle_deg(next.R, T.R) * M_PI / 180.0;
    const double dt = (next.t - T.t).norm() / scale_len;
    T = next;
    result.rms = rms;
    result.inliers = P.size();
    const double next_cutoff = std::max(settings.min_distance, std::min(cutoff, settings.cutoff_rms_factor * rms));
    const bool cutoff_settled = next_cutoff >= cutoff * 0.999;
    cutoff = next_cutoff;
    if (ds < settings.scale_stop && dr < settings.scale_stop && dt < settings.scale_stop && cutoff_settled) {
      result.converged = true;
      break;
    }
  }
  // Final statistics at the final pose and cut-off.
  result.T = T;
  result.cutoff = cutoff;
  {
    const Eigen::Matrix3d Rt = T.R.transpose();
    const Eigen::Vector3d inv_s = T.s.cwiseInverse();
    const Eigen::Matrix3d L = T.linear();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 512), [&](const auto& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) {
        const Eigen::Vector3d q = scan[i].cast<double>();
        const auto [j, d2] = templ_tree.nearest(inv_s.cwiseProduct(Rt * (q - T.t)).cast<float>());
        dist[i] = float((L * templ[j].cast<double>() + T.t - q).norm());
      }
    });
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
  }
  return result;
}

}  // namespace jishou
