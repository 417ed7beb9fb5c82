#include "scheduler/point_clusters.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "library/median.hpp"

namespace jishou {

double median_neighbour_distance(const std::vector<Eigen::Vector3d>& points) {
  std::vector<double> nn;
  for (std::size_t i = 0; i < points.size(); ++i) {
    double d = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < points.size(); ++j)
      if (i != j) d = std::min(d, (points[i] - points[j]).norm());
    nn.push_back(d);
  }
  return median(nn);
}

std::vector<int> link_clusters(const std::vector<Eigen::Vector3d>& points, double link, int* clusters) {
  std::vector<int> of(points.size(), -1);
  int n = 0;
  for (std::size_t s = 0; s < points.size(); ++s) {
    if (of[s] >= 0) continue;
    of[s] = n;
    std::vector<std::size_t> stack{s};
    while (!stack.empty()) {
      const std::size_t a = stack.back();
      stack.pop_back();
      for (std::size_t b = 0; b < points.size(); ++b)
        if (of[b] < 0 && (points[a] - points[b]).norm() <= link) of[b] = n, stack.push_back(b);
    }
    ++n;
  }
  if (clusters) *clusters = n;
  return of;
}

}  // namespace jishou
