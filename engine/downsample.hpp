// Point-set reduction: voxel-grid centroids and seeded random subsets. Deterministic.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

namespace jishou {

// One point per occupied voxel of edge `voxel` (m): the centroid of the points in it, in the
// order of the voxel keys (x-major), so the output does not depend on the input order's threads.
std::vector<Eigen::Vector3f> voxel_downsample(std::span<const Eigen::Vector3f> points, double voxel);

// Indices of `count` distinct points chosen uniformly with CounterRng(seed, ·), sorted ascending.
// count ≥ n returns every index.
std::vector<std::uint32_t> random_subset(std::size_t n, std::size_t count, std::uint64_t seed);

}  // namespace jishou
