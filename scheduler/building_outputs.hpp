// The end of one building in a run (internal to scheduler/run.cpp, on the serial writer): the
// building consistency check (ledger rows rewritten where a verdict changed), placements.json,
// roof.glb and preview.png written atomically, then the ledger marks the building done or failed.
#pragma once
#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/cloud.hpp"
#include "library/error.hpp"
#include "scheduler/ledger.hpp"
#include "scheduler/run.hpp"
#include "scheduler/run_plan.hpp"
#include "scheduler/template_store.hpp"

namespace jishou {

// Preview image size (pixels).
inline constexpr int kPreviewWidth = 960, kPreviewHeight = 720;

struct BuildingResult {
  const BuildingPlan& plan;
  const Cloud* cloud = nullptr;          // null when loading failed
  const std::string& load_error;
  ExitCode load_error_code = ExitCode::ok;
  std::chrono::steady_clock::time_point start;
  std::vector<ComponentOutcome>& components;  // in detection order; the consistency check may change verdicts
};

// Writes the building's outputs and finishes it in the ledger; returns its summary (as stored in
// the ledger, plus "seconds"), or nullopt when `cancelled()` turned true while rendering (nothing
// of the building is written then, so a resumed run redoes it). `buildings_written` counts the
// run's buildings for the "outputs" fault-injection point (maybe_test_crash).
std::optional<nlohmann::ordered_json> finish_building(BuildingResult& b, const RunSettings& st, const Library& lib,
                                                      TemplateStore& store, Ledger& ledger,
                                                      const std::function<bool()>& cancelled,
                                                      std::size_t& buildings_written);

}  // namespace jishou
