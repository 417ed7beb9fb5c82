#include "scheduler/run_plan.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "engine/backend_choice.hpp"
#include "library/sha256.hpp"
#include "scheduler/outputs.hpp"
#include "scheduler/photo_input.hpp"
#include "scheduler/ridge_infill.hpp"

namespace jishou {
namespace fs = std::filesystem;

namespace {

std::string hash_inputs(const BuildingInput& b) {
  std::string all = sha256_file_hex(b.dir / kBuildingFile) + sha256_file_hex(b.cloud);
  if (b.detections) all += sha256_file_hex(*b.detections);
  if (b.truth) all += sha256_file_hex(*b.truth);
  all += photo_inputs_hash(b);
  return sha256_hex(all);
}

// Missing zou shou where the ridge row rule puts one: extra detections (deterministic, so a
// resumed run plans the same ones), their ids made unique with primes.
void add_ridge_infill(BuildingPlan& p, const Library& lib, const RidgeInfillSettings& settings) {
  std::vector<Detection> inferred = ridge_infill(p.detections, p.input, lib, settings);
  for (auto& d : inferred) {
    while (std::any_of(p.detections.begin(), p.detections.end(), [&](const Detection& x) { return x.id == d.id; }))
      d.id += "'";
    p.detections.push_back(std::move(d));
  }
}

}  // namespace

std::string run_config_hash(const RunSettings& st, const Library& lib) {
  const nlohmann::ordered_json cfg = {
      {"format", "jishou-run-1"},
      {"seed", st.seed},
      {"crop_margin_fraction", st.crop_margin_fraction},
      {"crop_margin_m", st.crop_margin_m},
      {"centre_slack_fraction", st.centre_slack_fraction},
      {"max_proportion_change", st.max_proportion_change},
      {"threshold", st.rule.threshold},
      {"top_n", st.rule.top_n},
      {"preview", st.preview},
      {"ridge_infill", st.ridge_infill.enabled},
      {"consistency",
       {st.consistency.enabled, st.consistency.min_members, st.consistency.min_coverage_ratio,
        st.consistency.max_size_ratio}},
      {"library", sha256_file_hex(lib.dir / kCatalogueFile)}};
  nlohmann::ordered_json all = cfg;
  // The CPU path is the default and was never named; another backend's scores differ within its
  // bound, so it is part of the configuration (earlier ledgers of CPU runs still resume).
  if (st.backend != BackendKind::cpu) all["backend"] = backend_name(st.backend);
  return sha256_hex(all.dump());
}

RunPlan plan_run(const RunInputs& inputs, const RunSettings& st, const Library& lib, const std::string& config_hash,
                 Ledger& ledger) {
  RunPlan plan;
  std::size_t seq = 0;
  for (const auto& dir : inputs.buildings) {
    auto p = std::make_unique<BuildingPlan>();
    p->input = load_building(dir);
    const bool from_photos = detection_source(p->input) != "3d";
    if (p->input.detections && !from_photos) p->detections = read_detections(*p->input.detections);
    if (p->input.truth && st.scorer) p->scorer = st.scorer(*p->input.truth);
    p->input_hash = hash_inputs(p->input);
    const auto prev = ledger.building(p->input.id);
    const bool same = prev && prev->input_hash == p->input_hash && prev->config_hash == config_hash;
    if (same && (prev->status == BuildingStatus::done || prev->status == BuildingStatus::failed) &&
        fs::exists(st.out / p->input.id / "placements.json")) {
      nlohmann::ordered_json s = nlohmann::ordered_json::parse(prev->summary.empty() ? "{}" : prev->summary);
      s["resumed"] = "finished earlier";
      plan.finished_summaries.push_back(s);
      continue;
    }
    if (from_photos) {  // photos + model or image boxes → detections (reads the cloud once more)
      PhotoDetections pd = detections_from_photos(p->input);
      p->detections = std::move(pd.detections);
      p->photos = std::move(pd.report);
    }
    add_ridge_infill(*p, lib, st.ridge_infill);
    if (same) {
      for (const auto& c : ledger.components(p->input.id))
        if (c.index >= 0 && c.index < int(p->detections.size()))
          p->done[c.index] = outcome_from_json(nlohmann::json::parse(c.result), fmt::format("{} {}", kLedgerFile, p->input.id));
    }
    LedgerBuilding lb;
    lb.id = p->input.id;
    lb.dir = p->input.dir.string();
    lb.input_hash = p->input_hash;
    lb.config_hash = config_hash;
    lb.components = int(p->detections.size());
    ledger.plan_building(lb, same);
    p->seq0 = seq;
    seq += p->detections.size() + 1;
    plan.components_total += p->detections.size();
    plan.buildings.push_back(std::move(p));
  }
  return plan;
}

}  // namespace jishou
