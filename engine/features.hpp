// Local geometry features: PCA normals and FPFH (Rusu et al. 2009; 33 bins = 3 angles × 11).
// Parallel with oneTBB; every output depends only on the inputs (any thread count).
#pragma once
#include <Eigen/Core>
#include <array>
#include <span>
#include <vector>

namespace jishou {

class KdTree;

using Fpfh = std::array<float, 33>;

struct NormalSettings {
  int k = 12;                 // neighbours for the PCA plane (including the point)
  double max_radius = 0;      // m: neighbours beyond this are ignored (0: no limit)
};

// Unit normals by PCA of the k nearest neighbours (smallest-eigenvalue eigenvector), oriented
// away from `centre` (consistent for object-like shapes: n·(p − centre) ≥ 0). `tree` indexes points.
// Also returns per point the curvature λ0/(λ0+λ1+λ2) in `curvature` when non-null.
std::vector<Eigen::Vector3f> estimate_normals(std::span<const Eigen::Vector3f> points, const KdTree& tree,
                                              const Eigen::Vector3f& centre, const NormalSettings& settings,
                                              std::vector<float>* curvature = nullptr);

// Flips normals so that n·(p − centre) ≥ 0 (the orientation rule of estimate_normals).
void orient_away_from(std::span<const Eigen::Vector3f> points, std::span<Eigen::Vector3f> normals,
                      const Eigen::Vector3f& centre);

struct FpfhSettings {
  double radius = 0.05;        // m: neighbourhood of the SPFH and of the weighted sum
  int max_neighbours = 32;     // nearest this many inside the radius (bounds the cost; 64 measured no better)
};

// The three Darboux-frame pair features (θ, α, φ) of a source/target pair, with PCL's choice of
// source (the point whose normal makes the smaller angle with the connecting line). Exposed for tests.
Eigen::Vector3f pair_features(const Eigen::Vector3f& p1, const Eigen::Vector3f& n1, const Eigen::Vector3f& p2,
                              const Eigen::Vector3f& n2);

// FPFH of the points listed in `query` (indices into points), using all `points` as neighbours.
// Each 11-bin block sums to 100 (points with no neighbour get all zeros).
std::vector<Fpfh> compute_fpfh(std::span<const Eigen::Vector3f> points, std::span<const Eigen::Vector3f> normals,
                               const KdTree& tree, std::span<const std::uint32_t> query,
                               const FpfhSettings& settings);

}  // namespace jishou
