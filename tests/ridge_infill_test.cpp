// Ridge-rule infill: missing row positions of a fitted hip-ridge row become detections of their
// beast; occupied positions, short rows and inconsistent rows are left alone.
#include "scheduler/ridge_infill.hpp"
#include "scheduler/point_clusters.hpp"

#include <limits>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "library/catalogue.hpp"
#include "synth/starter_library.hpp"
#include "test_support.hpp"

using namespace jishou;
using Eigen::Vector3d;

namespace {

using test::starter;

std::string label_at(int k) {
  for (const auto& c : detector_classes())
    if (c.category == Category::zou_shou && c.beast == ridge_row_order()[std::size_t(k)].beast) return c.label;
  return "";
}

// A hip ridge going down and outwards from (0, 0, 10): row position k at A + k·S, box 0.3 m.
const Vector3d kA(6.0, 6.0, 7.0), kS(-0.42, -0.42, 0.3);
Vector3d at(int k) { return kA + double(k) * kS; }

Detection beast(int k, const std::string& id, Vector3d jitter = Vector3d::Zero()) {
  Detection d;
  d.id = id;
  d.label = label_at(k);
  d.confidence = 0.8;
  d.region.lo = at(k) + jitter - Vector3d::Constant(0.15);
  d.region.hi = at(k) + jitter + Vector3d::Constant(0.15);
  return d;
}

BuildingInput grade(int g) {
  // Copies of std::strings, not literals: GCC 12 -O3 warns (-Wrestrict, falsely) on a literal here.
  static const std::string kId("hall"), kRoof("DG");
  BuildingInput b;
  b.id = kId;
  b.roof_type = kRoof;
  b.grade = g;
  return b;
}

}  // namespace

TEST(RidgeInfill, FillsTheMissingPositionsOfARow) {
  // Grade 5: the immortal (0) and beasts 1..5; 2 (middle) and 5 (inner end) are missing, the
  // others carry ~2 cm of box noise.
  std::vector<Detection> ds;
  for (int k : {0, 1, 3, 4}) ds.push_back(beast(k, fmt::format("d{}", k), Vector3d(0.02 * (k % 2), -0.01, 0.015 * (k % 3 - 1))));
  const auto add = ridge_infill(ds, grade(5), starter());
  ASSERT_EQ(add.size(), 2u);
  EXPECT_EQ(add[0].id, "ridge0-2");
  EXPECT_EQ(add[0].label, label_at(2));
  EXPECT_EQ(add[1].id, "ridge0-5");
  EXPECT_EQ(add[1].label, label_at(5));
  for (const auto& d : add) {
    const int k = d.id.back() - '0';
    const Vector3d c = 0.5 * (d.region.lo + d.region.hi);
    // The line is the median fit of points within 2.5 cm of it: the prediction within 3 cm.
    EXPECT_LT((c - at(k)).norm(), 0.03) << d.id;
    EXPECT_NEAR(d.region.hi.x() - d.region.lo.x(), 0.3, 1e-9);
    EXPECT_DOUBLE_EQ(d.confidence, RidgeInfillSettings{}.confidence);
    EXPECT_TRUE(d.code.empty());
  }
}

// Members standing on the ridge (a floor 0.12 m under their centres) give the filled positions a
// floor as far under theirs; one member without a floor gives none.
TEST(RidgeInfill, AFilledPositionStandsAsTheMembersDo) {
  std::vector<Detection> ds;
  for (int k : {0, 1, 3}) {
    ds.push_back(beast(k, fmt::format("d{}", k)));
    ds.back().region.floor_z = at(k).z() - 0.12;
  }
  auto add = ridge_infill(ds, grade(3), starter());
  ASSERT_EQ(add.size(), 1u);
  ASSERT_TRUE(add[0].region.floor_z.has_value());
  // Exact boxes: the line through them is exact, the floor to rounding.
  EXPECT_NEAR(*add[0].region.floor_z, at(2).z() - 0.12, 1e-9);
  ds[1].region.floor_z.reset();
  add = ridge_infill(ds, grade(3), starter());
  ASSERT_EQ(add.size(), 1u);
  EXPECT_FALSE(add[0].region.floor_z.has_value());
}

TEST(RidgeInfill, LeavesOccupiedShortAndInconsistentRowsAlone) {
  std::vector<Detection> full;
  for (int k = 0; k <= 3; ++k) full.push_back(beast(k, fmt::format("d{}", k)));
  EXPECT_TRUE(ridge_infill(full, grade(3), starter()).empty()) << "nothing is missing";
  // A wrongly classified beast still occupies its place: 2 labelled as 3, position 3 empty → the
  // fit (medians) holds and position 3 is inferred, position 2 is not.
  std::vector<Detection> wrong = {beast(0, "a"), beast(1, "b"), beast(2, "c"), beast(4, "e")};
  wrong[2].label = label_at(3);
  const auto w = ridge_infill(wrong, grade(5), starter());
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0].id, "ridge0-3");
  EXPECT_EQ(w[1].id, "ridge0-5");
  // Another component at a missing position (a chui shou behind a short row): taken.
  std::vector<Detection> cs = {beast(0, "a"), beast(1, "b"), beast(2, "c")};
  Detection chui = beast(3, "cs");
  chui.label.clear();
  chui.code = "DGRDECS01";
  cs.push_back(chui);
  EXPECT_TRUE(ridge_infill(cs, grade(3), starter()).empty());
  // Two detections do not make a row; grade 0 and a disabled infill add nothing.
  EXPECT_TRUE(ridge_infill({beast(0, "a"), beast(2, "c")}, grade(5), starter()).empty());
  EXPECT_TRUE(ridge_infill(wrong, grade(0), starter()).empty());
  RidgeInfillSettings off;
  off.enabled = false;
  EXPECT_TRUE(ridge_infill(wrong, grade(5), starter(), off).empty());
  // Scattered labels (no line): left alone.
  std::vector<Detection> scattered = {beast(0, "a"), beast(1, "b"), beast(2, "c"), beast(3, "d")};
  scattered[1].label = label_at(4);
  scattered[2].label = label_at(0);
  EXPECT_TRUE(ridge_infill(scattered, grade(5), starter()).empty());
}

TEST(RidgeInfill, RowsOnSeparateRidgesAreFittedApart) {
  // Two ridges 8 m apart, each missing a different position.
  std::vector<Detection> ds;
  for (int k : {0, 1, 2, 4}) ds.push_back(beast(k, fmt::format("a{}", k)));
  for (int k : {0, 2, 3, 4}) {
    Detection d = beast(k, fmt::format("b{}", k));
    d.region.lo.y() -= 8, d.region.hi.y() -= 8;
    ds.push_back(d);
  }
  const auto add = ridge_infill(ds, grade(4), starter());
  ASSERT_EQ(add.size(), 2u);
  EXPECT_EQ(add[0].id, "ridge0-3");
  EXPECT_EQ(add[1].id, "ridge1-1");
  EXPECT_LT((0.5 * (add[1].region.lo + add[1].region.hi) - (at(1) - Vector3d(0, 8, 0))).norm(), 1e-6);
}

// The rows' clustering: two rows 0.45 m pitched, 3 m apart, and a lone point; linked at 2.5× the
// median neighbour distance (0.45 m) they come out as three clusters in first-point order.
TEST(PointClusters, RowsApartAndALonePoint) {
  std::vector<Eigen::Vector3d> p;
  for (int k = 0; k < 4; ++k) p.emplace_back(0.45 * k, 0, 0);
  for (int k = 0; k < 4; ++k) p.emplace_back(0.45 * k, 3, 0);
  p.emplace_back(10, 10, 0);
  EXPECT_NEAR(jishou::median_neighbour_distance(p), 0.45, 1e-12);
  int n = 0;
  const std::vector<int> c = jishou::link_clusters(p, 2.5 * 0.45, &n);
  EXPECT_EQ(n, 3);
  EXPECT_EQ(c, (std::vector<int>{0, 0, 0, 0, 1, 1, 1, 1, 2}));
  EXPECT_EQ(jishou::median_neighbour_distance({Eigen::Vector3d::Zero()}), std::numeric_limits<double>::infinity());
}
