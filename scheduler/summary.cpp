#include "scheduler/summary.hpp"

namespace jishou {

nlohmann::ordered_json complex_totals(const std::vector<nlohmann::ordered_json>& per_building) {
  int placed = 0, rejected = 0, skipped = 0, within = 0, truth_n = 0, misplaced = 0, missed = 0, false_pl = 0;
  bool any_truth = false;
  for (const auto& s : per_building) {
    placed += s.value("placed", 0);
    rejected += s.value("rejected", 0);
    skipped += s.value("skipped", 0);
    if (!s.contains("accuracy")) continue;
    any_truth = true;
    const auto& a = s["accuracy"];
    truth_n += a.value("truth_components", 0);
    within += a.value("placed_within_lod300", 0);
    misplaced += a.value("misplaced", 0);
    missed += a.value("missed", 0);
    false_pl += a.value("false_placements", 0);
  }
  nlohmann::ordered_json t = {
      {"components", placed + rejected + skipped}, {"placed", placed}, {"rejected", rejected}, {"skipped", skipped}};
  if (any_truth)
    t["accuracy"] = {{"truth_components", truth_n},
                     {"placed_within_lod300", within},
                     {"fraction_within_lod300", truth_n ? double(within) / truth_n : 0.0},
                     {"misplaced", misplaced},
                     {"false_placements", false_pl},
                     {"missed", missed}};
  return t;
}

}  // namespace jishou
