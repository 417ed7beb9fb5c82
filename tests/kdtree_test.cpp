// KdTree against brute force: exact index sets and order (ties by index), duplicates, empty, k > n.
#include "engine/kdtree.hpp"

#include <gtest/gtest.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "engine/nearest_index.hpp"
#include "library/error.hpp"
#include "library/random.hpp"

namespace jishou {
namespace {

using Pts = std::vector<Eigen::Vector3f>;

// Brute-force reference: every point sorted by (distance, index), same distance formula.
std::vector<std::pair<double, std::uint32_t>> brute(const Pts& pts, const Eigen::Vector3f& q) {
  std::vector<std::pair<double, std::uint32_t>> all;
  for (std::uint32_t i = 0; i < pts.size(); ++i) all.emplace_back(KdTree::squared_distance(q, pts[i]), i);
  std::sort(all.begin(), all.end());
  return all;
}

Pts random_cloud(std::size_t n, std::uint64_t seed, float scale) {
  CounterRng rng(seed, 0);
  Pts p(n);
  for (auto& v : p) v = Eigen::Vector3d(draw_zyx([&] { return rng.uniform(); }).data()).cast<float>() * scale;
  return p;
}

// Integer grid with every point repeated `dup` times: many exact distance ties.
Pts grid_cloud(int side, int dup) {
  Pts p;
  for (int x = 0; x < side; ++x)
    for (int y = 0; y < side; ++y)
      for (int z = 0; z < side; ++z)
        for (int d = 0; d < dup; ++d) p.emplace_back(float(x), float(y), float(z));
  return p;
}

void expect_knn_matches(const Pts& pts, const KdTree& tree, const Eigen::Vector3f& q, std::size_t k) {
  const auto ref = brute(pts, q);
  std::vector<std::uint32_t> idx(k + 1, 0xDEADBEEF);
  std::vector<float> sq(k + 1, -1.0f);
  const std::size_t n = tree.knn(q, k, idx.data(), sq.data());
  ASSERT_EQ(n, std::min(k, pts.size()));
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(idx[i], ref[i].second) << "rank " << i << " of k=" << k;
    EXPECT_EQ(sq[i], float(ref[i].first)) << "rank " << i;
  }
  EXPECT_EQ(idx[n], 0xDEADBEEF) << "knn wrote past its count";
}

void expect_radius_matches(const Pts& pts, const KdTree& tree, const Eigen::Vector3f& q, float r) {
  const auto ref = brute(pts, q);
  std::vector<std::uint32_t> idx{7, 7, 7};  // must be cleared
  std::vector<float> sq{1.0f};
  tree.radius(q, r, idx, sq);
  const double r2 = double(r) * double(r);
  std::size_t expected = 0;
  while (expected < ref.size() && ref[expected].first <= r2) ++expected;
  ASSERT_EQ(idx.size(), expected) << "radius " << r;
  ASSERT_EQ(sq.size(), expected);
  for (std::size_t i = 0; i < expected; ++i) {
    EXPECT_EQ(idx[i], ref[i].second);
    EXPECT_EQ(sq[i], float(ref[i].first));
  }
}

TEST(KdTree, RandomCloudKnnNearestRadiusMatchBruteForce) {
  const Pts pts = random_cloud(3000, 11, 2.0f);
  const KdTree tree(pts, 8);
  ASSERT_EQ(tree.size(), pts.size());
  const Pts queries = random_cloud(200, 12, 2.4f);  // some queries outside the cloud's box
  for (const auto& q : queries) {
    for (std::size_t k : {1u, 5u, 40u}) expect_knn_matches(pts, tree, q, k);
    const auto ref = brute(pts, q);
    const auto [i, d] = tree.nearest(q);
    EXPECT_EQ(i, ref[0].second);
    EXPECT_EQ(d, float(ref[0].first));
    expect_radius_matches(pts, tree, q, 0.15f);
  }
}

TEST(KdTree, NearestWithinIsTheNearestOrNothing) {
  // Reaches below, at and above the nearest distance (inclusive at equality), queries far outside.
  const Pts pts = random_cloud(3000, 21, 2.0f);
  const KdTree tree(pts, 8);
  const Pts queries = random_cloud(300, 22, 4.0f);
  int found = 0, empty = 0;
  for (const auto& q : queries) {
    const auto ref = brute(pts, q);
    const float d = std::sqrt(float(ref[0].first));
    for (float reach : {0.5f * d, d * (1 + 1e-5f), 2.0f * d + 0.01f, 0.05f, 10.0f}) {
      const auto [i, d2] = tree.nearest_within(q, reach);
      if (ref[0].first <= double(reach) * double(reach)) {
        EXPECT_EQ(i, ref[0].second) << "reach " << reach;
        EXPECT_EQ(d2, float(ref[0].first));
        ++found;
      } else {
        EXPECT_EQ(i, std::numeric_limits<std::uint32_t>::max()) << "reach " << reach;
        EXPECT_TRUE(std::isinf(d2));
        ++empty;
      }
    }
  }
  EXPECT_GT(found, 300);
  EXPECT_GT(empty, 300);
  // Ties by index, as nearest().
  const Pts lattice = grid_cloud(5, 3);
  const KdTree lt(lattice, 4);
  for (const Eigen::Vector3f& q : {Eigen::Vector3f(2, 3, 1), Eigen::Vector3f(2.5f, 2.5f, 2.5f), Eigen::Vector3f(0.5f, 0, 0)})
    EXPECT_EQ(lt.nearest_within(q, 1.0f).first, brute(lattice, q)[0].second);
  EXPECT_THROW(tree.nearest_within(queries[0], -1.0f), UsageError);
  EXPECT_THROW(tree.nearest_within(queries[0], std::numeric_limits<float>::infinity()), UsageError);
  EXPECT_EQ(KdTree(Pts{}).nearest_within(queries[0], 1.0f).first, std::numeric_limits<std::uint32_t>::max());
}

TEST(KdTree, KnnWithinIsTheKnnPrefixInsideTheRadius) {
  // Random cloud and the duplicate lattice (ties by index): knn_within(k, r) must equal the
  // entries of knn(k) with squared distance <= r², in order, for radii below, at and above them.
  const Pts pts = random_cloud(3000, 41, 2.0f);
  const Pts lattice = grid_cloud(5, 3);
  for (const Pts* cloud : {&pts, &lattice}) {
    const KdTree tree(*cloud, 8);
    const Pts queries = random_cloud(100, 42, 4.0f);
    for (const auto& q : queries)
      for (std::size_t k : {1u, 7u, 33u})
        for (float r : {0.05f, 0.2f, 1.0f, 1.5f, 100.0f}) {
          std::vector<std::uint32_t> ki(k), wi(k);
          std::vector<float> kd(k), wd(k);
          const std::size_t nk = tree.knn(q, k, ki.data(), kd.data());
          const std::size_t nw = tree.knn_within(q, k, r, wi.data(), wd.data());
          std::size_t expect = 0;
          while (expect < nk && double(kd[expect]) <= double(r) * double(r) * (1 + 1e-6)) ++expect;
          ASSERT_EQ(nw, expect) << "k " << k << " r " << r;
          for (std::size_t i = 0; i < nw; ++i) {
            EXPECT_EQ(wi[i], ki[i]);
            EXPECT_EQ(wd[i], kd[i]);
          }
        }
  }
  EXPECT_THROW(KdTree(pts).knn_within(pts[0], 3, -1.0f, nullptr, nullptr), UsageError);
}

TEST(NearestIndex, BoundedGridAndTreePathsAgreeWithBruteForce) {
  // Cell 0.1: reaches ≤ 0.15 take the grid, longer ones the bounded tree; both must return the
  // exact nearest point within the reach (distances as the float tree computes them) or nothing.
  const Pts pts = random_cloud(4000, 31, 1.0f);
  const NearestIndex index(pts, 0.1f);
  const Pts queries = random_cloud(400, 32, 1.6f);
  for (const auto& q : queries) {
    const auto ref = brute(pts, q);
    for (float reach : {0.03f, 0.12f, 0.2f, 0.6f}) {
      const auto [i, d2] = index.nearest_within(q, reach);
      if (ref[0].first <= double(reach) * double(reach) * (1 - 1e-6)) {
        ASSERT_NE(i, VoxelGrid::none) << "reach " << reach;
        EXPECT_NEAR(d2, float(ref[0].first), 1e-6f) << "reach " << reach;
      } else if (ref[0].first > double(reach) * double(reach) * (1 + 1e-6)) {
        EXPECT_EQ(i, VoxelGrid::none) << "reach " << reach;
      }
    }
  }
}

TEST(KdTree, GridWithDuplicatesBreaksTiesByIndex) {
  // Each lattice point appears 3 times; queries on lattice points, cell centres, edge midpoints
  // have dozens of exactly equal distances, so any tie rule other than "smaller index" fails.
  const Pts pts = grid_cloud(6, 3);
  for (int leaf : {1, 4, 16}) {
    const KdTree tree(pts, leaf);
    for (const Eigen::Vector3f& q : {Eigen::Vector3f(2, 3, 1), Eigen::Vector3f(2.5f, 2.5f, 2.5f),
                                    Eigen::Vector3f(0.5f, 0, 0), Eigen::Vector3f(-1, -1, -1),
                                    Eigen::Vector3f(5, 5, 5)}) {
      for (std::size_t k : {1u, 2u, 3u, 4u, 7u, 8u, 9u, 25u, 26u, 27u}) expect_knn_matches(pts, tree, q, k);
      for (float r : {0.0f, 0.5f, 1.0f, std::sqrt(2.0f), std::sqrt(3.0f) / 2.0f, 2.0f})
        expect_radius_matches(pts, tree, q, r);
      const auto ref = brute(pts, q);
      EXPECT_EQ(tree.nearest(q).first, ref[0].second) << "leaf " << leaf;
    }
  }
}

TEST(KdTree, AllPointsIdentical) {
  const Pts pts(100, Eigen::Vector3f(1, 2, 3));
  const KdTree tree(pts, 4);
  std::vector<std::uint32_t> idx(10);
  std::vector<float> sq(10);
  ASSERT_EQ(tree.knn(Eigen::Vector3f(1, 2, 3), 10, idx.data(), sq.data()), 10u);
  for (std::uint32_t i = 0; i < 10; ++i) {
    EXPECT_EQ(idx[i], i);
    EXPECT_EQ(sq[i], 0.0f);
  }
  EXPECT_EQ(tree.nearest(Eigen::Vector3f(0, 0, 0)).first, 0u);
  EXPECT_FLOAT_EQ(tree.nearest(Eigen::Vector3f(0, 0, 0)).second, 14.0f);
  std::vector<std::uint32_t> ri;
  std::vector<float> rs;
  tree.radius(Eigen::Vector3f(1, 2, 3), 0.0f, ri, rs);  // inclusive: all 100 at distance 0
  EXPECT_EQ(ri.size(), 100u);
}

TEST(KdTree, KLargerThanSizeReturnsAllSorted) {
  const Pts pts = random_cloud(7, 3, 1.0f);
  const KdTree tree(pts);
  expect_knn_matches(pts, tree, Eigen::Vector3f(0.5f, 0.5f, 0.5f), 50);
  std::vector<std::uint32_t> idx(1);
  std::vector<float> sq(1);
  EXPECT_EQ(tree.knn(Eigen::Vector3f::Zero(), 0, idx.data(), sq.data()), 0u);
}

TEST(KdTree, EmptyTree) {
  const KdTree tree(Pts{});
  EXPECT_EQ(tree.size(), 0u);
  EXPECT_TRUE(tree.empty());
  std::uint32_t idx = 0;
  float sq = 0;
  EXPECT_EQ(tree.knn(Eigen::Vector3f::Zero(), 3, &idx, &sq), 0u);
  std::vector<std::uint32_t> ri{1};
  std::vector<float> rs{1};
  tree.radius(Eigen::Vector3f::Zero(), 10.0f, ri, rs);
  EXPECT_TRUE(ri.empty());
  EXPECT_TRUE(rs.empty());
  EXPECT_THROW(tree.nearest(Eigen::Vector3f::Zero()), UsageError);
}

TEST(KdTree, CopiesPointsAndSurvivesMove) {
  Pts pts = random_cloud(500, 5, 1.0f);
  const Pts original = pts;
  KdTree a(pts);
  pts.assign(500, Eigen::Vector3f(100, 100, 100));  // caller's array changes: tree unaffected
  KdTree b = std::move(a);
  const Eigen::Vector3f q(0.3f, 0.6f, 0.1f);
  EXPECT_EQ(b.nearest(q).first, brute(original, q)[0].second);
  EXPECT_EQ(b.points(), original);
}

TEST(KdTree, BadInputsThrow) {
  Pts pts = random_cloud(10, 1, 1.0f);
  pts[4].y() = std::numeric_limits<float>::quiet_NaN();
  try {
    KdTree t(pts);
    FAIL() << "NaN point accepted";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("point 4"), std::string::npos) << e.what();
  }
  pts[4].y() = std::numeric_limits<float>::infinity();
  EXPECT_THROW(KdTree{pts}, DataError);
  pts[4].y() = 0;
  EXPECT_THROW(KdTree(pts, 0), UsageError);
  const KdTree tree(pts);
  const Eigen::Vector3f nan_q(0, std::numeric_limits<float>::quiet_NaN(), 0);
  std::uint32_t idx;
  float sq;
  std::vector<std::uint32_t> ri;
  std::vector<float> rs;
  EXPECT_THROW(tree.nearest(nan_q), UsageError);
  EXPECT_THROW(tree.knn(nan_q, 1, &idx, &sq), UsageError);
  EXPECT_THROW(tree.radius(nan_q, 1.0f, ri, rs), UsageError);
  EXPECT_THROW(tree.radius(Eigen::Vector3f::Zero(), -1.0f, ri, rs), UsageError);
  EXPECT_THROW(tree.radius(Eigen::Vector3f::Zero(), std::numeric_limits<float>::quiet_NaN(), ri, rs), UsageError);
}

}  // namespace
}  // namespace jishou

namespace jishou {
namespace {

TEST(KdTree, ConcurrentQueriesEqualSerialOnes) {
  const Pts pts = random_cloud(20000, 21, 1.0f);
  const KdTree tree(pts);
  const Pts queries = random_cloud(20000, 22, 1.0f);
  std::vector<std::uint32_t> serial(queries.size()), parallel(queries.size());
  for (std::size_t i = 0; i < queries.size(); ++i) serial[i] = tree.nearest(queries[i]).first;
  tbb::parallel_for(std::size_t(0), queries.size(), [&](std::size_t i) {
    std::uint32_t idx[4];
    float sq[4];
    tree.knn(queries[i], 4, idx, sq);
    parallel[i] = idx[0];
  });
  EXPECT_EQ(serial, parallel);
}

}  // namespace
}  // namespace jishou
