// Complex-wide totals of per-building run summaries, shared by a local run's summary and a
// cluster run's gather.
#pragma once
#include <vector>

#include <nlohmann/json.hpp>

namespace jishou {

// {"components", "placed", "rejected", "skipped"} summed over `per_building`, and "accuracy"
// (truth components, placed within LoD 300 and its fraction, misplaced, false placements, missed)
// when any building has a truth.json. Entries without counts (pending buildings) add nothing.
nlohmann::ordered_json complex_totals(const std::vector<nlohmann::ordered_json>& per_building);

}  // namespace jishou
