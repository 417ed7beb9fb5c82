#include "engine/kdtree.hpp"

#include <nanoflann.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <fmt/format.h>
#include <limits>

#include "library/error.hpp"

namespace jishou {
namespace {

// nanoflann dataset adaptor over the copied points.
struct Dataset {
  std::vector<Eigen::Vector3f> pts;
  std::size_t kdtree_get_point_count() const { return pts.size(); }
  float kdtree_get_pt(std::uint32_t i, std::size_t dim) const { return pts[i][Eigen::Index(dim)]; }
  template <class Bbox>
  bool kdtree_get_bbox(Bbox&) const {
    return false;
  }
};

// Squared L2 in double (the same formula as KdTree::squared_distance), so that the bounds
// nanoflann prunes with carry no float rounding.
struct Metric {
  using ElementType = float;
  using DistanceType = double;
  const Dataset& data;
  explicit Metric(const Dataset& d) : data(d) {}
  double evalMetric(const float* a, std::uint32_t b, std::size_t) const {
    return KdTree::squared_distance(Eigen::Vector3f(a[0], a[1], a[2]), data.pts[b]);
  }
  template <typename U, typename V>
  double accum_dist(const U a, const V b, const std::size_t) const {
    const double d = double(a) - double(b);
    return d * d;
  }
};

using Index = nanoflann::KDTreeSingleIndexAdaptor<Metric, Dataset, 3, std::uint32_t>;

// nanoflann rejects a candidate unless dist < worstDist() and prunes a branch unless its lower
// bound <= worstDist(). Returning the current worst inflated by a relative 1e-9 (far above the
// double rounding of nanoflann's incremental bound) lets equal-distance candidates reach
// addPoint, which then breaks the tie by index exactly.
inline double inflate(double d) { return d * (1.0 + 1e-9) + 1e-30; }

inline bool before(double da, std::uint32_t ia, double db, std::uint32_t ib) {
  return da < db || (da == db && ia < ib);
}

class NearestSet {
 public:
  NearestSet() = default;
  // Only points with squared distance <= bound are candidates (branches beyond it are pruned).
  explicit NearestSet(double bound) : dist_(bound), bounded_(true) {}
  using DistanceType = double;
  using IndexType = std::uint32_t;
  std::size_t size() const { return index_ == kNone ? 0 : 1; }
  bool full() const { return index_ != kNone; }
  bool addPoint(double d, std::uint32_t i) {
    if (before(d, i, dist_, index_)) {
      dist_ = d;
      index_ = i;
    }
    return true;
  }
  double worstDist() const {
    return index_ == kNone && !bounded_ ? std::numeric_limits<double>::max() : inflate(dist_);
  }
  std::uint32_t index() const { return index_; }
  double dist() const { return dist_; }
  bool found() const { return index_ != kNone; }

 private:
  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  double dist_ = std::numeric_limits<double>::infinity();
  std::uint32_t index_ = kNone;
  bool bounded_ = false;
};

class KnnSet {
 public:
  using DistanceType = double;
  using IndexType = std::uint32_t;
  // `bound`: only points with squared distance <= bound are kept (branches beyond it are pruned).
  KnnSet(std::size_t k, std::uint32_t* idx, double* d, double bound = std::numeric_limits<double>::infinity())
      : cap_(k), idx_(idx), d_(d), bound_(bound) {}
  std::size_t size() const { return n_; }
  bool full() const { return n_ == cap_; }
  bool addPoint(double d, std::uint32_t i) {
    if (d > bound_) return true;
    if (n_ == cap_ && !before(d, i, d_[n_ - 1], idx_[n_ - 1])) return true;
    std::size_t j = n_ < cap_ ? n_++ : n_ - 1;  // slot freed (the worst is dropped when full)
    while (j > 0 && before(d, i, d_[j - 1], idx_[j - 1])) {
      d_[j] = d_[j - 1];
      idx_[j] = idx_[j - 1];
      --j;
    }
    d_[j] = d;
    idx_[j] = i;
    return true;
  }
  double worstDist() const {
    if (n_ < cap_) return std::isfinite(bound_) ? inflate(bound_) : std::numeric_limits<double>::max();
    return inflate(d_[n_ - 1]);
  }

 private:
  std::size_t cap_;
  std::size_t n_ = 0;
  std::uint32_t* idx_;
  double* d_;
  double bound_;
};

class RadiusSet {
 public:
  using DistanceType = double;
  using IndexType = std::uint32_t;
  RadiusSet(double r2, std::vector<std::pair<double, std::uint32_t>>& out) : r2_(r2), out_(out) {}
  std::size_t size() const { return out_.size(); }
  bool full() const { return true; }
  bool addPoint(double d, std::uint32_t i) {
    if (d <= r2_) out_.emplace_back(d, i);
    return true;
  }
  double worstDist() const { return inflate(r2_); }

 private:
  double r2_;
  std::vector<std::pair<double, std::uint32_t>>& out_;
};

void check_query(const Eigen::Vector3f& q, const char* what) {
  if (!q.allFinite())
    throw UsageError(fmt::format("KdTree::{}: query point ({}, {}, {}) is not finite", what, q.x(), q.y(), q.z()));
}

}  // namespace

struct KdTree::Impl {
  Dataset data;
  std::unique_ptr<Index> index;  // refers to `data`; Impl never moves once built
};

KdTree::KdTree(std::span<const Eigen::Vector3f> points, int leaf_size) : impl_(std::make_unique<Impl>()) {
  if (leaf_size < 1) throw UsageError(fmt::format("KdTree: leaf size must be >= 1 (got {})", leaf_size));
  if (points.size() >= std::size_t(std::numeric_limits<std::uint32_t>::max()))
    throw UsageError(fmt::format("KdTree: {} points exceed the 32-bit index range", points.size()));
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite())
      throw DataError(fmt::format("KdTree: point {} ({}, {}, {}) is not finite", i, points[i].x(), points[i].y(),
                                  points[i].z()));
  }
  impl_->data.pts.assign(points.begin(), points.end());
  impl_->index = std::make_unique<Index>(3, impl_->data,
                                         nanoflann::KDTreeSingleIndexAdaptorParams(std::size_t(leaf_size)));
}

KdTree::~KdTree() = default;
KdTree::KdTree(KdTree&&) noexcept = default;
KdTree& KdTree::operator=(KdTree&&) noexcept = default;

std::size_t KdTree::size() const { return impl_->data.pts.size(); }
const std::vector<Eigen::Vector3f>& KdTree::points() const { return impl_->data.pts; }

std::size_t KdTree::knn_bounded(const Eigen::Vector3f& q, std::size_t k, double bound, std::uint32_t* indices,
                                float* sq_dists) const {
  std::array<double, 64> small{};
  std::vector<double> big;
  double* d = small.data();
  if (k > small.size()) {
    big.resize(k);
    d = big.data();
  }
  KnnSet set(k, indices, d, bound);
  impl_->index->findNeighbors(set, q.data(), nanoflann::SearchParams());
  const std::size_t n = set.size();
  for (std::size_t i = 0; i < n; ++i) sq_dists[i] = float(d[i]);
  return n;
}

std::size_t KdTree::knn(const Eigen::Vector3f& q, std::size_t k, std::uint32_t* indices, float* sq_dists) const {
  check_query(q, "knn");
  k = std::min(k, size());
  if (k == 0) return 0;
  return knn_bounded(q, k, std::numeric_limits<double>::infinity(), indices, sq_dists);
}

std::size_t KdTree::knn_within(const Eigen::Vector3f& q, std::size_t k, float radius, std::uint32_t* indices,
                               float* sq_dists) const {
  check_query(q, "knn_within");
  if (!(radius >= 0.0f) || !std::isfinite(radius))
    throw UsageError(fmt::format("KdTree::knn_within: radius must be finite and >= 0 (got {})", radius));
  k = std::min(k, size());
  if (k == 0) return 0;
  return knn_bounded(q, k, double(radius) * double(radius), indices, sq_dists);
}

std::pair<std::uint32_t, float> KdTree::nearest(const Eigen::Vector3f& q) const {
  check_query(q, "nearest");
  if (empty()) throw UsageError("KdTree::nearest: the tree is empty");
  NearestSet set;
  impl_->index->findNeighbors(set, q.data(), nanoflann::SearchParams());
  return {set.index(), float(set.dist())};
}

std::pair<std::uint32_t, float> KdTree::nearest_within(const Eigen::Vector3f& q, float reach) const {
  check_query(q, "nearest_within");
  if (!(reach >= 0.0f) || !std::isfinite(reach))
    throw UsageError(fmt::format("KdTree::nearest_within: reach must be finite and >= 0 (got {})", reach));
  if (empty()) return {std::numeric_limits<std::uint32_t>::max(), std::numeric_limits<float>::infinity()};
  NearestSet set(double(reach) * double(reach));
  impl_->index->findNeighbors(set, q.data(), nanoflann::SearchParams());
  if (!set.found()) return {std::numeric_limits<std::uint32_t>::max(), std::numeric_limits<float>::infinity()};
  return {set.index(), float(set.dist())};
}

void KdTree::radius(const Eigen::Vector3f& q, float r, std::vector<std::uint32_t>& idx, std::vector<float>& sq) const {
  check_query(q, "radius");
  if (!(r >= 0.0f) || !std::isfinite(r))
    throw UsageError(fmt::format("KdTree::radius: radius must be finite and >= 0 (got {})", r));
  idx.clear();
  sq.clear();
  if (empty()) return;
  std::vector<std::pair<double, std::uint32_t>> found;
  RadiusSet set(double(r) * double(r), found);
  impl_->index->findNeighbors(set, q.data(), nanoflann::SearchParams());
  std::sort(found.begin(), found.end());
  idx.reserve(found.size());
  sq.reserve(found.size());
  for (const auto& [d, i] : found) {
    idx.push_back(i);
    sq.push_back(float(d));
  }
}

}  // namespace jishou
