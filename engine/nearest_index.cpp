#include "engine/nearest_index.hpp"

#include <cmath>
#include <limits>
#include <nanoflann.hpp>

namespace jishou {

namespace {
struct Points {
  const std::vector<Eigen::Vector3f>* p;
  std::size_t kdtree_get_point_count() const { return p->size(); }
  float kdtree_get_pt(std::size_t i, std::size_t d) const { return (*p)[i][int(d)]; }
  template <class B> bool kdtree_get_bbox(B&) const { return false; }
};
using FloatTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Points>, Points, 3, std::uint32_t>;
}  // namespace

struct NearestIndex::Tree {
  Points adaptor;
  FloatTree index;
  explicit Tree(const std::vector<Eigen::Vector3f>* p)
      : adaptor{p}, index(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10)) {
    index.buildIndex();
  }
};

NearestIndex::NearestIndex(std::span<const Eigen::Vector3f> points, float cell)
    : points_(points.begin(), points.end()), grid_(points, cell) {
  tree_ = std::make_unique<Tree>(&points_);
}

NearestIndex::~NearestIndex() = default;

std::pair<std::uint32_t, float> NearestIndex::nearest(const Eigen::Vector3f& q) const {
  std::uint32_t idx = 0;
  float d2 = std::numeric_limits<float>::infinity();
  nanoflann::KNNResultSet<float, std::uint32_t> rs(1);
  rs.init(&idx, &d2);
  tree_->index.findNeighbors(rs, q.data(), nanoflann::SearchParams());
  return {idx, d2};
}

std::size_t NearestIndex::memory_bytes() const {
  return points_.capacity() * sizeof(Eigen::Vector3f) + grid_.memory_bytes() + tree_->index.usedMemory(tree_->index);
}

std::pair<std::uint32_t, float> NearestIndex::nearest_within(const Eigen::Vector3f& q, float reach) const {
  if (points_.empty()) return {VoxelGrid::none, std::numeric_limits<float>::infinity()};
  if (reach <= 1.5f * grid_.cell()) return grid_.nearest_within(q, reach);
  // Bounded search: the result set starts at the reach, so branches beyond it are pruned (a far
  // query stops at once instead of walking to the nearest point). Candidates must beat the current
  // worst strictly, as in nearest(): the same point is found whenever it is within the reach.
  std::uint32_t idx = VoxelGrid::none;
  float d2 = std::numeric_limits<float>::infinity();
  nanoflann::KNNResultSet<float, std::uint32_t> rs(1);
  rs.init(&idx, &d2);
  d2 = std::nextafter(reach * reach, std::numeric_limits<float>::infinity());
  tree_->index.findNeighbors(rs, q.data(), nanoflann::SearchParams());
  if (rs.size() == 0 || d2 > reach * reach) return {VoxelGrid::none, std::numeric_limits<float>::infinity()};
  return {idx, d2};
}

}  // namespace jishou
