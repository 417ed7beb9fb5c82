// Compute backends for the data-parallel stages of registration — FPFH, feature matching and
// SAC-IA hypothesis scoring — so the pipeline can run them on the oneTBB CPU path or as OpenCL
// kernels. Interface only: engine/backend_choice.hpp makes the implementations (make_backend).
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "engine/feature_match.hpp"
#include "engine/features.hpp"
#include "engine/sac_ia.hpp"
#include "engine/similarity.hpp"

namespace jishou {

class KdTree;

enum class BackendKind { cpu, opencl, automatic };

// One pose's score: Σ huber(min(d, cap), δ) over the score points (m²) and how many have d ≤ inlier_distance.
struct PoseScore {
  double penalty_sum = 0;
  std::uint32_t agree = 0;
};

// Scores many poses (template → scan) of fixed score points against one scan (made per SAC-IA run).
class PoseScorer {
 public:
  virtual ~PoseScorer() = default;
  virtual std::vector<PoseScore> score(std::span<const Similarity> poses) const = 0;
  // m: bound on |distance used − exact nearest scan distance| per point (0: exact).
  virtual double distance_error() const = 0;
};

class ComputeBackend {
 public:
  virtual ~ComputeBackend() = default;
  virtual std::string name() const = 0;
  // Same contract as jishou::compute_fpfh.
  virtual std::vector<Fpfh> compute_fpfh(std::span<const Eigen::Vector3f> points, std::span<const Eigen::Vector3f> normals,
                                         const KdTree& tree, std::span<const std::uint32_t> query,
                                         const FpfhSettings& settings) const = 0;
  // Same contract as jishou::match_features (ties by the smaller target index).
  virtual FeatureMatches match_features(std::span<const Fpfh> queries, std::span<const Fpfh> targets,
                                        std::size_t k) const = 0;
  // Scorer of poses over `score_points` against the scan indexed by `scan_tree`, using
  // settings.huber_delta, penalty_cap and inlier_distance (the penalty_sum of sac_ia).
  virtual std::unique_ptr<PoseScorer> make_scorer(const KdTree& scan_tree, std::span<const Eigen::Vector3f> score_points,
                                                  const SacIaSettings& settings) const = 0;
};

}  // namespace jishou
