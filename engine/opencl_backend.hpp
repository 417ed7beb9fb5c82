// OpenCL kernels (kernels/cl/*.cl) for FPFH, feature correspondences and SAC-IA hypothesis
// scoring, mirroring the engine's definitions; the engine's oneTBB functions are their oracle.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "engine/backend.hpp"
#include "engine/feature_match.hpp"
#include "engine/features.hpp"
#include "engine/sac_ia.hpp"
#include "engine/distance_field.hpp"

namespace jishou {

namespace cl {
class Device;
struct DeviceInfo;
}  // namespace cl

// FPFH neighbour lists as compute_fpfh forms them (nearest max_neighbours+1 by KdTree, self and
// points beyond the radius dropped, nearest first), compressed: point i's are [start[i], start[i+1]).
struct NeighbourLists {
  std::vector<std::uint32_t> start;  // n + 1 offsets
  std::vector<std::uint32_t> index;
  std::vector<float> sq_dist;        // m²
};
NeighbourLists fpfh_neighbours(std::span<const Eigen::Vector3f> points, const KdTree& tree, const FpfhSettings& settings);

class OpenClBackend {
 public:
  static constexpr std::size_t max_k = 32;  // largest k of match_features
  // On Device::shared() (JISHOU_OPENCL_DEVICE); builds the three programs. Throws
  // cl::NoDeviceError when there is no device, cl::KernelBuildError on a build failure.
  OpenClBackend();
  explicit OpenClBackend(cl::Device& device);
  const cl::DeviceInfo& device() const;

  // compute_fpfh: neighbour lists on the host (KdTree), SPFH and the weighted sum on the device.
  std::vector<Fpfh> compute_fpfh(std::span<const Eigen::Vector3f> points, std::span<const Eigen::Vector3f> normals,
                                 const KdTree& tree, std::span<const std::uint32_t> query,
                                 const FpfhSettings& settings) const;
  // match_features by brute force on the device; ties by the smaller target index. UsageError when k > max_k.
  FeatureMatches match_features(std::span<const Fpfh> queries, std::span<const Fpfh> targets, std::size_t k) const;
  // Penalty sums of many poses at once, distances from `field` (error ≤ field.error_bound()),
  // with settings.huber_delta, inlier_distance (the field's cap is the penalty cap).
  std::vector<PoseScore> score_hypotheses(std::span<const Similarity> poses, std::span<const Eigen::Vector3f> score_points,
                                          const DistanceField& field, const SacIaSettings& settings) const;
  // A scorer keeping `field` and the score points on the device across batches.
  std::unique_ptr<PoseScorer> make_scorer(std::shared_ptr<const DistanceField> field,
                                          std::span<const Eigen::Vector3f> score_points,
                                          const SacIaSettings& settings) const;

 private:
  cl::Device* device_;
};

}  // namespace jishou
