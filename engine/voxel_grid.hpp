// Exact radius-limited nearest neighbour on a uniform grid: the fast path of ICP, where every
// query only needs the nearest point within a cut-off. Copies the points; queries are const and
// thread-safe; ties go to the smaller index, so results match KdTree::nearest within the radius.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <span>
#include <utility>
#include <vector>

namespace jishou {

class VoxelGrid {
 public:
  static constexpr std::uint32_t none = std::numeric_limits<std::uint32_t>::max();

  // Cells of edge `cell` (m) over the points' bounding box; the edge grows if the box would need
  // more than `max_cells` cells (still exact, only slower).
  VoxelGrid(std::span<const Eigen::Vector3f> points, float cell, std::size_t max_cells = 1u << 22);

  float cell() const { return cell_; }
  std::size_t size() const { return points_.size(); }
  // Nearest point with squared distance ≤ radius², as (index, squared distance), or (none, +inf).
  std::pair<std::uint32_t, float> nearest_within(const Eigen::Vector3f& q, float radius) const;
  // Heap bytes held (cell starts, sorted points, their indices).
  std::size_t memory_bytes() const;

 private:
  float cell_;
  Eigen::Vector3f lo_;
  Eigen::Vector3i dims_;
  std::vector<std::uint32_t> start_;      // cell c holds order_[start_[c] .. start_[c+1])
  std::vector<Eigen::Vector3f> points_;   // sorted by cell
  std::vector<std::uint32_t> index_;      // original index of points_[i]
};

}  // namespace jishou
