// Distance field of a scan for SAC-IA scoring on a device: a regular grid of nodes over the scan's
// bounding box plus a margin ≥ cap, each node holding the exact nearest-scan-point distance
// (KdTree, capped at `cap`); lookups interpolate trilinearly. The distance is 1-Lipschitz, so a
// lookup is within half the cell diagonal, e = (√3/2)·cell, of min(exact distance, cap); beyond
// the node box the distance exceeds the margin, so the capped value there (cap) is exact.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace jishou {

class KdTree;

struct DistanceFieldSettings {
  double cap = 0.05;            // m: stored distances are min(d, cap) (SAC-IA's penalty_cap)
  double max_error = 0.0025;    // m: wanted lookup error bound e; cell = 2e/√3
  std::size_t max_nodes = std::size_t(1) << 25;  // memory bound (4 bytes a node): the cell grows to fit
};

class DistanceField {
 public:
  // Builds the field of the points indexed by `tree` (not kept). Throws UsageError for an empty
  // tree or settings that are not finite and > 0.
  DistanceField(const KdTree& tree, const DistanceFieldSettings& settings);

  // min(distance to the scan, cap), trilinear between nodes; the same float operations as score.cl.
  float lookup(const Eigen::Vector3f& q) const;
  // m: the bound on |lookup(q) − min(exact distance, cap)|, (√3/2)·cell.
  double error_bound() const { return 0.8660254037844386 * double(cell_); }

  float cell() const { return cell_; }
  float inv_cell() const { return inv_cell_; }
  float cap() const { return cap_; }
  const Eigen::Vector3f& origin() const { return origin_; }  // position of node (0, 0, 0)
  const Eigen::Vector3i& dims() const { return dims_; }      // nodes per axis (each ≥ 2)
  const std::vector<float>& values() const { return values_; }  // x fastest, then y, then z
  std::size_t kd_queries() const { return kd_queries_; }      // nearest-point queries the build made

 private:
  Eigen::Vector3f origin_ = Eigen::Vector3f::Zero();
  Eigen::Vector3i dims_ = Eigen::Vector3i::Constant(2);
  float cell_ = 0, inv_cell_ = 0, cap_ = 0;
  std::vector<float> values_;
  std::size_t kd_queries_ = 0;
};

}  // namespace jishou
