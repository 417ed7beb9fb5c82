// Feature correspondences: for each query descriptor, the k most similar target descriptors
// (L2 in the 33-D FPFH space) through a nanoflann k-d tree; parallel, deterministic.
#pragma once
#include <cstdint>
#include <span>
#include <vector>

#include "engine/features.hpp"

namespace jishou {

struct FeatureMatches {
  std::size_t k = 0;                  // candidates per query
  std::vector<std::uint32_t> target;  // query i's j-th most similar target: target[i*k + j]
  std::vector<float> sq_dist;         // its squared descriptor distance
};

// k most similar `targets` for every descriptor of `queries` (k clamped to targets.size()).
FeatureMatches match_features(std::span<const Fpfh> queries, std::span<const Fpfh> targets, std::size_t k);

}  // namespace jishou
