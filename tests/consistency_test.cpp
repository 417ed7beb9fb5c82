// Building consistency: the placed components of one kind judged against each other (support
// and size), idempotently; small groups and other kinds untouched.
#include "scheduler/consistency.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "synth/starter_library.hpp"
#include "test_support.hpp"

using namespace jishou;

namespace {

using test::first_code;
using test::starter;

ComponentOutcome placed(const std::string& code, double coverage, double scale, int index) {
  ComponentOutcome o;
  o.index = index;
  o.detection = fmt::format("d{}", index);
  o.code = code;
  o.status = ComponentStatus::placed;
  o.reason = "registered";
  o.has_pose = true;
  o.coverage = coverage;
  o.scale = Eigen::Vector3d::Constant(scale);
  o.lod = 300;
  return o;
}

const auto kPrior = [](const std::string&) { return 1.0; };

}  // namespace

TEST(Consistency, RejectsTheUnsupportedAndTheOddSizedAndIsIdempotent) {
  const std::string zs = first_code(Category::zou_shou), ts = first_code(Category::tao_shou);
  std::vector<ComponentOutcome> c;
  for (int i = 0; i < 6; ++i) c.push_back(placed(zs, 0.85 + 0.01 * i, 1.0 + 0.02 * i, i));  // median cov 0.875, size 1.05
  c.push_back(placed(zs, 0.40, 1.05, 6));   // 0.40 < 0.5 × median → rejected (support)
  c.push_back(placed(zs, 0.90, 1.40, 7));   // 1.40 / 1.05 = 1.33 > 1.25 → rejected (size)
  c.push_back(placed(zs, 0.90, 0.80, 8));   // 1.05 / 0.80 = 1.31 → rejected (size)
  c.push_back(placed(zs, 0.45, 1.26, 9));   // 0.45 ≥ 0.44, 1.26 / 1.05 = 1.2 → kept
  for (int i = 0; i < 3; ++i) c.push_back(placed(ts, 0.5, 1.0 + i, 10 + i));  // three tao shou: not judged
  ComponentOutcome rej = placed(zs, 0.1, 1.0, 13);
  rej.status = ComponentStatus::rejected;
  rej.reason = "RMS too large";  // rejected by registration: not judged, not counted
  c.push_back(rej);
  const auto changed = check_consistency(c, starter(), kPrior);
  ASSERT_EQ(changed, (std::vector<std::size_t>{6, 7, 8}));
  for (std::size_t i : changed) {
    EXPECT_EQ(c[i].status, ComponentStatus::rejected);
    EXPECT_EQ(c[i].lod, 0);
    EXPECT_EQ(c[i].reason.rfind(kConsistencyReason, 0), 0u) << c[i].reason;
  }
  EXPECT_NE(c[6].reason.find("supports 40 %"), std::string::npos) << c[6].reason;
  EXPECT_NE(c[7].reason.find("1.3"), std::string::npos) << c[7].reason;
  EXPECT_EQ(c[9].status, ComponentStatus::placed);
  EXPECT_EQ(c[13].reason, "RMS too large");
  // Again (a resumed run judges the rows it reads back): nothing changes.
  const auto before = c;
  EXPECT_TRUE(check_consistency(c, starter(), kPrior).empty());
  for (std::size_t i = 0; i < c.size(); ++i) EXPECT_EQ(c[i].reason, before[i].reason);
  // Size is the scale over the code's nominal prior: a variant whose mesh is half as large is
  // fitted at twice the scale and is consistent once its prior (twice as large) divides it.
  std::string zs2;
  for (const auto& e : starter().entries)
    if (e.category == Category::zou_shou && e.code != zs) zs2 = e.code;
  ASSERT_FALSE(zs2.empty());
  std::vector<ComponentOutcome> mixed;
  for (int i = 0; i < 4; ++i) mixed.push_back(placed(zs, 0.9, 1.0, i));
  mixed.push_back(placed(zs2, 0.9, 2.0, 4));
  std::vector<ComponentOutcome> unscaled = mixed;
  EXPECT_TRUE(check_consistency(mixed, starter(), [&](const std::string& code) { return code == zs2 ? 2.0 : 1.0; }).empty());
  EXPECT_EQ(check_consistency(unscaled, starter(), kPrior), (std::vector<std::size_t>{4}));
  ConsistencySettings off;
  off.enabled = false;
  std::vector<ComponentOutcome> again = before;
  again[0].coverage = 0.01;
  EXPECT_TRUE(check_consistency(again, starter(), kPrior, off).empty());
}
