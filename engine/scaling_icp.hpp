// Fine registration: scaling ICP with a bounded per-axis scale (the seed's Eq. 4–6).
// Minimises Σ |R·S·p_i + t − q_i|² over correspondences, S = diag(s1, s2, s3), a_j ≤ s_j ≤ b_j,
// alternating closed-form updates of correspondences, R (SVD), S (per axis, clamped) and t.
#pragma once
#include <Eigen/Core>
#include <optional>
#include <span>

#include "engine/cloud.hpp"
#include "engine/similarity.hpp"

namespace jishou {

class NearestIndex;

struct ScalingIcpSettings {
  int max_iterations = 30;          // correspondence updates (the seed's iteration cap)
  double scale_stop = 1e-4;         // stop when max_j |Δs_j|/s_j and the pose change fall below this
  Eigen::Vector3d scale_lo = Eigen::Vector3d::Constant(0.5);  // a_j: lower bound of s_j
  Eigen::Vector3d scale_hi = Eigen::Vector3d::Constant(2.0);  // b_j: upper bound of s_j
  bool isotropic = false;           // force s1 = s2 = s3 (the peers' model), still bounded
  double max_distance = 0.05;       // m: initial correspondence cut-off (world units)
  double min_distance = 0.004;      // m: the cut-off never shrinks below this (≈ 3 σ of scan noise)
  double cutoff_rms_factor = 3.0;   // next cut-off = max(min_distance, factor · inlier RMS)
  int inner_iterations = 8;         // R/S alternations per correspondence update
  bool point_to_plane = false;      // isotropic similarity by point-to-plane Gauss–Newton (needs template normals);
                                    // converges in far fewer iterations; per-axis scale stays point-to-point
  std::size_t reverse_points = 1000;  // also match this many template points to the scan (symmetric ICP; needs the scan tree)
  // Set: the template axis that stands on world +z (the scan frame's z is up). The start must
  // already stand it so; every step then turns only about z (yaw) and translates.
  std::optional<Eigen::Vector3d> upright_axis;
};

struct ScalingIcpResult {
  Similarity T;                 // template → scan (local frame of the scan)
  double rms = 0;               // m, RMS distance of the final inlier pairs
  std::size_t inliers = 0;      // pairs within the final cut-off
  double inlier_ratio = 0;      // inliers / scan points used
  double cutoff = 0;            // m, final correspondence cut-off
  int iterations = 0;
  bool converged = false;       // stopped on the ΔS criterion rather than the cap
};

// The rotation that stands template axis `up` on +z, turned about z to maximise tr(Rᵀ M).
Eigen::Matrix3d upright_rotation(const Eigen::Matrix3d& M, const Eigen::Vector3d& up);

// Closed-form update for fixed pairs p_i → q_i (weights optional): starts from `init`'s S and
// alternates R = SVD(Σ b (S a)ᵀ) (with an upright axis: the best turn about z of it standing up),
// s_j = clamp(Σ a_j c_j / Σ a_j², a_j, b_j), t = q̄ − R S p̄.
Similarity solve_scaled_pairs(std::span<const Eigen::Vector3d> p, std::span<const Eigen::Vector3d> q,
                              std::span<const double> w, const Similarity& init,
                              const ScalingIcpSettings& settings);

// ICP from scan points to the template: each scan point q is matched to its nearest template
// point (searched in the template frame through T⁻¹), pairs beyond the cut-off are trimmed.
// `templ` indexes the template (local coordinates). With settings.reverse_points > 0 and
// `scan_index` (indexing `scan`), template points are also matched to their nearest scan point
// (both directions trimmed by the same cut-off). Thread-safe, deterministic.
// `templ_normals` (one unit normal per template point) is used by settings.point_to_plane.
ScalingIcpResult scaling_icp(const NearestIndex& templ, std::span<const Eigen::Vector3f> scan, const Similarity& init,
                             const ScalingIcpSettings& settings, const NearestIndex* scan_index = nullptr,
                             std::span<const Eigen::Vector3f> templ_normals = {});

}  // namespace jishou
