#include "engine/feature_match.hpp"

#include <oneapi/tbb/parallel_for.h>

#include <nanoflann.hpp>

namespace jishou {

namespace {
struct FpfhAdaptor {
  std::span<const Fpfh> data;
  std::size_t kdtree_get_point_count() const { return data.size(); }
  float kdtree_get_pt(std::size_t i, std::size_t d) const { return data[i][d]; }
  template <class B> bool kdtree_get_bbox(B&) const { return false; }
};
using FpfhTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, FpfhAdaptor>, FpfhAdaptor,
                                                     33, std::uint32_t>;
}  // namespace

FeatureMatches match_features(std::span<const Fpfh> queries, std::span<const Fpfh> targets, std::size_t k) {
  FeatureMatches m;
  m.k = std::min(k, targets.size());
  if (m.k == 0 || queries.empty()) return m;
  FpfhAdaptor adaptor{targets};
  FpfhTree tree(33, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  tree.buildIndex();
  m.target.resize(queries.size() * m.k);
  m.sq_dist.resize(queries.size() * m.k);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, queries.size(), 64), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i)
      tree.knnSearch(queries[i].data(), m.k, &m.target[i * m.k], &m.sq_dist[i * m.k]);
  });
  return m;
}

}  // namespace jishou
