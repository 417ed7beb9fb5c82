// Nearest-neighbour lookups with a reach, the hot path of ICP and of hypothesis scoring: a
// VoxelGrid for short reaches and a float k-d tree (nanoflann) beyond them. Copies the points;
// const queries are thread-safe and deterministic (fixed traversal; grid ties by smaller index).
#pragma once
#include <Eigen/Core>
#include <memory>
#include <span>
#include <utility>
#include <vector>

#include "engine/voxel_grid.hpp"

namespace jishou {

class NearestIndex {
 public:
  // `cell` (m): the grid edge; reaches up to 1.5 cells use the grid.
  NearestIndex(std::span<const Eigen::Vector3f> points, float cell);
  ~NearestIndex();
  NearestIndex(const NearestIndex&) = delete;
  NearestIndex& operator=(const NearestIndex&) = delete;

  const std::vector<Eigen::Vector3f>& points() const { return points_; }
  std::size_t size() const { return points_.size(); }
  // Nearest point within `reach` as (index, squared distance), or (VoxelGrid::none, +inf).
  std::pair<std::uint32_t, float> nearest_within(const Eigen::Vector3f& q, float reach) const;
  // Nearest point (index, squared distance); the index must not be empty.
  std::pair<std::uint32_t, float> nearest(const Eigen::Vector3f& q) const;
  // Heap bytes held (the points, the grid, the tree's nodes and index array).
  std::size_t memory_bytes() const;

 private:
  struct Tree;
  std::vector<Eigen::Vector3f> points_;
  std::unique_ptr<Tree> tree_;
  VoxelGrid grid_;
};

}  // namespace jishou
