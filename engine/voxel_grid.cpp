#include "engine/voxel_grid.hpp"

#include <algorithm>
#include <cmath>

namespace jishou {

VoxelGrid::VoxelGrid(std::span<const Eigen::Vector3f> points, float cell, std::size_t max_cells)
    : cell_(cell > 0 ? cell : 1.0f) {
  lo_.setZero();
  dims_.setOnes();
  if (points.empty()) {
    start_.assign(2, 0);
    return;
  }
  Eigen::Vector3f lo = points[0], hi = points[0];
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  lo_ = lo;
  const auto dims_for = [&](float c) {
    Eigen::Vector3i d;
    for (int a = 0; a < 3; ++a) d(a) = std::max(1, int(std::floor((hi(a) - lo(a)) / c)) + 1);
    return d;
  };
  dims_ = dims_for(cell_);
  while (double(dims_.x()) * dims_.y() * dims_.z() > double(max_cells)) {
    cell_ *= 1.25f;
    dims_ = dims_for(cell_);
  }
  const std::size_t ncell = std::size_t(dims_.x()) * std::size_t(dims_.y()) * std::size_t(dims_.z());
  std::vector<std::uint32_t> cell_of(points.size());
  start_.assign(ncell + 1, 0);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f r = (points[i] - lo_) / cell_;
    const int x = std::min(dims_.x() - 1, int(r.x())), y = std::min(dims_.y() - 1, int(r.y())),
              z = std::min(dims_.z() - 1, int(r.z()));
    cell_of[i] = std::uint32_t((std::size_t(z) * dims_.y() + y) * dims_.x() + x);
    ++start_[cell_of[i] + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) start_[c + 1] += start_[c];
  std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
  points_.resize(points.size());
  index_.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {  // stable: ascending index inside a cell
    const std::uint32_t at = fill[cell_of[i]]++;
    points_[at] = points[i];
    index_[at] = std::uint32_t(i);
  }
}

std::size_t VoxelGrid::memory_bytes() const {
  return start_.capacity() * sizeof(std::uint32_t) + points_.capacity() * sizeof(Eigen::Vector3f) +
         index_.capacity() * sizeof(std::uint32_t);
}

std::pair<std::uint32_t, float> VoxelGrid::nearest_within(const Eigen::Vector3f& q, float radius) const {
  std::uint32_t best = none;
  float best_d2 = radius * radius;
  bool found = false;
  const Eigen::Vector3f a = (q - lo_).array() - radius, b = (q - lo_).array() + radius;
  int lo[3], hi[3];
  for (int k = 0; k < 3; ++k) {
    lo[k] = std::max(0, int(std::floor(a(k) / cell_)));
    hi[k] = std::min(dims_(k) - 1, int(std::floor(b(k) / cell_)));
    if (lo[k] > hi[k]) return {none, std::numeric_limits<float>::infinity()};
  }
  for (int z = lo[2]; z <= hi[2]; ++z)
    for (int y = lo[1]; y <= hi[1]; ++y) {
      const std::size_t row = (std::size_t(z) * dims_.y() + y) * dims_.x();
      const std::uint32_t s = start_[row + lo[0]], e = start_[row + hi[0] + 1];
      for (std::uint32_t i = s; i < e; ++i) {
        const float d2 = (points_[i] - q).squaredNorm();
        if (d2 < best_d2 || (d2 == best_d2 && (!found || index_[i] < best))) {
          best_d2 = d2;
          best = index_[i];
          found = true;
        }
      }
    }
  if (!found) return {none, std::numeric_limits<float>::infinity()};
  return {best, best_d2};
}

}  // namespace jishou
