// Typed statuses: each word round-trips, unknown words are refused, JSON carries the word (never
// the enum's number), and a ledger holding a status this version does not know is refused by name.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <nlohmann/json.hpp>

#include "detection/outcome.hpp"
#include "library/error.hpp"
#include "scheduler/ledger.hpp"
#include "tests/test_support.hpp"

namespace {
using namespace jishou;

TEST(Statuses, WordsRoundTripAndUnknownWordsAreRefused) {
  for (ComponentStatus s : {ComponentStatus::placed, ComponentStatus::rejected, ComponentStatus::skipped})
    EXPECT_EQ(parse_component_status(to_string(s)), s);
  for (BuildingStatus s : {BuildingStatus::pending, BuildingStatus::done, BuildingStatus::failed})
    EXPECT_EQ(parse_building_status(to_string(s)), s);
  for (RunStatus s : {RunStatus::running, RunStatus::finished, RunStatus::cancelled, RunStatus::failed, RunStatus::interrupted})
    EXPECT_EQ(parse_run_status(to_string(s)), s);
  EXPECT_FALSE(parse_component_status("Placed"));
  EXPECT_FALSE(parse_component_status(""));
  EXPECT_FALSE(parse_building_status("running"));
  EXPECT_FALSE(parse_run_status("done"));
}

TEST(Statuses, JsonCarriesTheWord) {
  nlohmann::json j;
  j["c"] = ComponentStatus::rejected;
  j["b"] = BuildingStatus::failed;
  j["r"] = RunStatus::cancelled;
  EXPECT_EQ(j.dump(), R"({"b":"failed","c":"rejected","r":"cancelled"})");
  ComponentOutcome o;
  o.status = ComponentStatus::placed;
  EXPECT_EQ(outcome_to_json(o)["status"], "placed");
  EXPECT_EQ(outcome_from_json(outcome_to_json(o), "row").status, ComponentStatus::placed);
  nlohmann::json bad = outcome_to_json(o);
  bad["status"] = "misplaced";
  try {
    outcome_from_json(bad, "ledger.sqlite hall");
    FAIL() << "an unknown status was read";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown status 'misplaced'"), std::string::npos) << e.what();
  }
}

TEST(Statuses, ALedgerWithAnUnknownStatusIsRefusedByName) {
  const test::TempDir tmp;
  const std::filesystem::path dir = tmp.path();
  {
    Ledger l(dir, true);
    LedgerBuilding b;
    b.id = "hall";
    b.dir = "/x";
    l.plan_building(b, false);
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir / kLedgerFile).c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "UPDATE buildings SET status = 'halfway'", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  const Ledger l(dir, false);
  try {
    l.buildings();
    FAIL() << "an unknown building status was read";
  } catch (const DataError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(kLedgerFile), std::string::npos) << m;
    EXPECT_NE(m.find("unknown building status 'halfway'"), std::string::npos) << m;
  }
}

}  // namespace
