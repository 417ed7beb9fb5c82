// One size grade per building: the grade estimated from the first fits of the large components,
// the rows it refits, the merge of a refit, the refit record's round trip through JSON; and end to
// end, a realistic survey's sparse beasts placed at the grade or skipped for sparseness.
#include "scheduler/size_grade.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "synth/starter_library.hpp"
#include "test_support.hpp"

using namespace jishou;
namespace fs = std::filesystem;

namespace {

using test::first_code;
using test::starter;

ComponentOutcome fit(const std::string& code, ComponentStatus status, double scale, int index) {
  ComponentOutcome o;
  o.index = index;
  o.detection = fmt::format("d{}", index);
  o.code = code;
  o.status = status;
  o.reason = status == ComponentStatus::placed ? "registered" : "no type passed the LoD";
  o.has_pose = true;
  o.scale = Eigen::Vector3d::Constant(scale);
  o.tried = {code};
  o.lod = status == ComponentStatus::placed ? 300 : 0;
  return o;
}

const ScalePrior kPrior = [](const std::string&) { return 1.0; };

}  // namespace

TEST(SizeGrade, MedianOfThePlacedLargeComponentsOnly) {
  const std::string ws = first_code(Category::wen_shou), cs = first_code(Category::chui_shou),
                    ts = first_code(Category::tao_shou), zs = first_code(Category::zou_shou);
  std::vector<ComponentOutcome> c = {fit(ws, ComponentStatus::placed, 1.20, 0), fit(cs, ComponentStatus::placed, 1.22, 1),
                                     fit(ts, ComponentStatus::placed, 1.25, 2), fit(cs, ComponentStatus::rejected, 0.7, 3),
                                     fit(zs, ComponentStatus::placed, 0.8, 4),  fit(zs, ComponentStatus::placed, 0.8, 5)};
  SizeGrade g = estimate_size_grade(c, starter(), kPrior);
  EXPECT_EQ(g.members, 3);  // the rejected chui shou and the zou shou do not count
  EXPECT_DOUBLE_EQ(g.grade, 1.22);
  // A refitted row counts by its first fit: the grade does not move when its refit is replayed.
  c[2].refit_grade = 1.22, c[2].first_status = ComponentStatus::placed, c[2].first_scale = Eigen::Vector3d::Constant(1.25);
  c[2].scale = Eigen::Vector3d::Constant(1.0);
  EXPECT_DOUBLE_EQ(estimate_size_grade(c, starter(), kPrior).grade, 1.22);
  // Too few members: no grade, nothing refitted.
  c.resize(2);
  g = estimate_size_grade(c, starter(), kPrior);
  EXPECT_EQ(g.grade, 0);
  EXPECT_TRUE(refit_candidates(c, g, kPrior).empty());
}

TEST(SizeGrade, RefitsRejectedAndOffGradeFitsOnce) {
  const std::string zs = first_code(Category::zou_shou);
  const SizeGrade g{1.2, 5};
  const SizeGradeSettings s;  // band 6 %
  std::vector<ComponentOutcome> c = {fit(zs, ComponentStatus::placed, 1.2 * 1.05, 0),   // inside the band
                                     fit(zs, ComponentStatus::placed, 1.2 * 1.07, 1),   // just outside
                                     fit(zs, ComponentStatus::placed, 1.2 / 1.07, 2),   // just outside, below
                                     fit(zs, ComponentStatus::rejected, 1.2, 3),        // rejected after a registration
                                     fit(zs, ComponentStatus::skipped, 1.0, 4)};
  c[4].tried.clear();  // never registered (no candidate): nothing to refit
  ComponentOutcome squat = fit(zs, ComponentStatus::placed, 1.2, 6);
  squat.scale.z() = 1.2 / 1.09;  // the mean within the band, its height beyond the axis band (8 %)
  c.push_back(squat);
  ComponentOutcome again = fit(zs, ComponentStatus::rejected, 0.5, 5);
  again.refit_grade = 1.2;  // refitted already
  c.push_back(again);
  EXPECT_EQ(refit_candidates(c, g, kPrior, s), (std::vector<std::size_t>{1, 2, 3, 5}));
}

TEST(SizeGrade, MergeKeepsAPlacedRefitAndRejectsAnOffGradeFirstFit) {
  const std::string zs = first_code(Category::zou_shou);
  const SizeGrade g{1.2, 4};
  const ComponentOutcome first = fit(zs, ComponentStatus::placed, 0.9, 7);
  ComponentOutcome ok = fit(zs, ComponentStatus::placed, 1.21, 7);
  ok.reason = "RMS fine";
  ComponentOutcome m = merge_refit(first, ok, g, kPrior);
  EXPECT_EQ(m.status, ComponentStatus::placed);
  EXPECT_DOUBLE_EQ(m.scale.x(), 1.21);
  EXPECT_DOUBLE_EQ(m.refit_grade, 1.2);
  EXPECT_EQ(m.first_status, ComponentStatus::placed);
  EXPECT_DOUBLE_EQ(m.first_scale.x(), 0.9);
  EXPECT_NE(m.reason.find("refitted at the building's size grade 1.200"), std::string::npos) << m.reason;
  // The same refit seen front for back (turned 180° about the up axis): ambiguous, rejected.
  ComponentOutcome turned = ok;
  turned.T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix() * 1.21;
  m = merge_refit(first, turned, g, kPrior);
  EXPECT_EQ(m.status, ComponentStatus::rejected);
  EXPECT_NE(m.reason.find("ambiguous pose"), std::string::npos) << m.reason;
  EXPECT_NE(m.reason.find("turns 180°"), std::string::npos) << m.reason;
  turned.T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix() * 1.21;  // 17°: kept
  EXPECT_EQ(merge_refit(first, turned, g, kPrior).status, ComponentStatus::placed);
  ComponentOutcome bad = fit(zs, ComponentStatus::rejected, 1.2, 7);
  bad.reason = "no type passed the LoD (RMS too high)";
  m = merge_refit(first, bad, g, kPrior);
  EXPECT_EQ(m.status, ComponentStatus::rejected);  // placed off the grade, and the grade does not fit either
  EXPECT_EQ(m.lod, 0);
  EXPECT_DOUBLE_EQ(m.scale.x(), 0.9);               // the first fit's pose kept for the record
  EXPECT_NE(m.reason.find("its size is 0.75× the building's size grade"), std::string::npos) << m.reason;
  EXPECT_NE(m.reason.find("RMS too high"), std::string::npos);
  // The refit record survives the ledger's JSON bit for bit; a bad record is a DataError.
  const ComponentOutcome back = outcome_from_json(nlohmann::json::parse(outcome_to_json(m).dump()), "row");
  EXPECT_DOUBLE_EQ(back.refit_grade, 1.2);
  EXPECT_EQ(back.first_status, ComponentStatus::placed);
  EXPECT_DOUBLE_EQ(back.first_scale.z(), 0.9);
  nlohmann::json broken = outcome_to_json(m);
  broken["refit"]["first_status"] = "maybe";
  EXPECT_THROW(outcome_from_json(broken, "row"), DataError);
}

// End to end on a realistic survey (UAV flight lines and ground stations, 3 cm): the run places
// most components within LoD 300 with none more than 2 cm off, and what it cannot fit for lack of
// points it skips with the measured count — never placed — against what its kind needs (a ridge
// beast 30 points, a tile end 15). The floor is the measured figure with a margin (this building:
// 26 of 34 within LoD 300, 0 misplaced, its 4 tile ends placed on 15–29 points).
TEST(SizeGrade, RealisticSurveyPlacesAtTheGradeOrSkipsHonestly) {
  const test::TempDir t;
  ASSERT_EQ(test::run_cli(fmt::format("synth --roof-type SA --grade 3 --seed 5 --false-positives 0 --perfect-detector --id hall --out '{}/hall'",
                                      t.path().string())).exit_code, 0);
  const test::CliResult r = test::run_cli(fmt::format("run '{}/hall' --out '{}/o' --json", t.path().string(), t.path().string()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto pj = nlohmann::json::parse(std::ifstream(t.path() / "o/hall/placements.json"));
  const auto& acc = pj["accuracy"];
  EXPECT_EQ(acc["misplaced"], 0) << acc.dump();
  EXPECT_EQ(acc["false_placements"], 0) << acc.dump();
  EXPECT_GE(acc["placed_within_lod300"].get<int>(), int(0.5 * acc["truth_components"].get<int>())) << acc.dump();
  int refitted = 0, tile_ends_placed = 0;
  for (const auto& c : pj["components"]) {
    if (c.contains("refit")) ++refitted;
    const std::string reason = c["reason"];
    const bool tile_end = c["class"] == "goutou" || c["class"] == "dishui";
    tile_ends_placed += tile_end && c["status"] == "placed";
    if (reason.rfind("too sparse", 0) == 0) {
      EXPECT_EQ(c["status"], "skipped") << reason;
      EXPECT_NE(reason.find(tile_end ? "(need 15)" : "(need 30)"), std::string::npos) << c["class"] << ": " << reason;
    }
  }
  EXPECT_GT(refitted, 0);  // the grade was used
  EXPECT_GT(tile_ends_placed, 0);
}
