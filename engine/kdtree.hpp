// Exact k-nearest-neighbour and radius search over a float32 point array (nanoflann inside).
// The tree COPIES the points, so the caller's array may die after construction. All queries are
// const and safe to call concurrently from many threads. Distances are squared Euclidean, computed
// in double from the float coordinates (see squared_distance) and returned rounded to float.
// Ties (equal distance) are broken by the smaller point index, so results are deterministic.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <span>
#include <utility>
#include <vector>

namespace jishou {

class KdTree {
 public:
  // Builds the tree over a copy of `points` (leaf_size >= 1 points per leaf). Throws DataError
  // when a point is not finite, UsageError when leaf_size < 1 or there are >= 2^32 points.
  explicit KdTree(std::span<const Eigen::Vector3f> points, int leaf_size = 16);
  ~KdTree();
  KdTree(KdTree&&) noexcept;
  KdTree& operator=(KdTree&&) noexcept;

  std::size_t size() const;
  bool empty() const { return size() == 0; }
  // The copied points, in input order (indices returned by queries index this array).
  const std::vector<Eigen::Vector3f>& points() const;

  // The k nearest points to q: writes min(k, size) indices and squared distances (m^2) sorted by
  // (distance, index) ascending and returns that count. Throws UsageError for a non-finite q.
  std::size_t knn(const Eigen::Vector3f& q, std::size_t k, std::uint32_t* indices, float* sq_dists) const;
  // The same among the points with squared distance <= radius^2 (inclusive): the first entries of
  // knn() that lie within the radius, found without walking beyond it.
  std::size_t knn_within(const Eigen::Vector3f& q, std::size_t k, float radius, std::uint32_t* indices,
                         float* sq_dists) const;
  // Nearest point (index, squared distance m^2); the fast path for ICP. Throws UsageError when
  // the tree is empty or q is not finite.
  std::pair<std::uint32_t, float> nearest(const Eigen::Vector3f& q) const;
  // The same within `reach` (inclusive): (index, squared distance), or (UINT32_MAX, +inf) when no
  // point is that close; far queries stop early. Throws UsageError for a non-finite q or reach.
  std::pair<std::uint32_t, float> nearest_within(const Eigen::Vector3f& q, float reach) const;
  // All points with squared distance <= radius^2 (inclusive), sorted by (distance, index); `idx`
  // and `sq` are cleared first. Throws UsageError for a non-finite q or radius < 0.
  void radius(const Eigen::Vector3f& q, float radius, std::vector<std::uint32_t>& idx,
              std::vector<float>& sq) const;

  // The distance every query uses: ((dx^2 + dy^2) + dz^2) in double, dx = double(a.x) - double(b.x).
  static double squared_distance(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    const double dx = double(a.x()) - double(b.x());
    const double dy = double(a.y()) - double(b.y());
    const double dz = double(a.z()) - double(b.z());
    return dx * dx + dy * dy + dz * dz;
  }

 private:
  struct Impl;
  std::size_t knn_bounded(const Eigen::Vector3f& q, std::size_t k, double bound, std::uint32_t* indices,
                          float* sq_dists) const;
  std::unique_ptr<Impl> impl_;
};

}  // namespace jishou
