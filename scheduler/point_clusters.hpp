// Single-linkage clusters of a few points (rows of ridge beasts): the link distance from the
// points' own median nearest-neighbour distance. Quadratic: meant for tens to hundreds of points.
#pragma once
#include <Eigen/Core>
#include <vector>

namespace jishou {

// The median over the points of the distance to their nearest other point (infinity for one point).
double median_neighbour_distance(const std::vector<Eigen::Vector3d>& points);

// The cluster of each point (0, 1, … in order of each cluster's first point): points closer than
// `link` share a cluster, transitively.
std::vector<int> link_clusters(const std::vector<Eigen::Vector3d>& points, double link, int* clusters = nullptr);

}  // namespace jishou
