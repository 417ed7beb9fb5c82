#include "scheduler/run_plan.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <map>

#include "engine/backend_choice.hpp"
#include "engine/cloud_io.hpp"
#include "scheduler/cloud_detections.hpp"
#include "library/catalogue.hpp"
#include "library/log.hpp"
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
// resumed run plans the same ones), their ids made unique with primes; the rows' members get the
// row's heading as their facing prior.
void add_ridge_infill(BuildingPlan& p, const Library& lib, const RidgeInfillSettings& settings) {
  std::vector<std::pair<std::size_t, Eigen::Vector3d>> facings;
  std::vector<Detection> inferred = ridge_infill(p.detections, p.input, lib, settings, &facings);
  for (const auto& [i, f] : facings)  // the rows' heading, where nothing better says it
    if (!p.detections[i].facing) p.detections[i].facing = f;
  for (auto& d : inferred) {
    while (std::any_of(p.detections.begin(), p.detections.end(), [&](const Detection& x) { return x.id == d.id; }))
      d.id += "'";
    p.detections.push_back(std::move(d));
  }
}

// Whether the library has a template of `e`'s kind (category and beast) for `roof_type`.
bool has_kind_for_roof(const Library& lib, const Entry& e, const std::string& roof_type) {
  for (const Entry& o : lib.entries)
    if (o.category == e.category && o.beast == e.beast && o.code.compare(0, 2, roof_type) == 0) return true;
  return false;
}

// Rule violations of the inputs are said, not silently taken: a grade the ridge rule does not allow
// for the roof type, and detections mostly coded for another roof type although the library has
// the same kind of template for building.toml's.
void warn_on_rule_violations(const BuildingInput& b, const std::vector<Detection>& detections, const Library& lib) {
  const fs::path file = b.dir / kBuildingFile;
  if (b.roof_type.empty()) return;
  if (const RuleCheck rc = b.grade >= 0 ? check_ridge_count(b.roof_type, b.grade) : RuleCheck{}; !rc.ok)
    log_warn("{}: grade {} on a {} roof: {} (the ridge rows are still checked against it)", file.string(), b.grade,
             b.roof_type, rc.reasons.front());
  std::map<std::string, int> roofs;
  int coded = 0, other = 0;
  for (const Detection& d : detections) {
    const Entry* e = d.code.empty() ? nullptr : lib.find(d.code);
    if (!e) continue;
    ++coded;
    if (e->code.compare(0, 2, b.roof_type) != 0 && has_kind_for_roof(lib, *e, b.roof_type)) {
      ++other;
      ++roofs[e->code.substr(0, 2)];
    }
  }
  if (other == 0 || 2 * other <= coded) return;
  const auto most = std::max_element(roofs.begin(), roofs.end(), [](const auto& x, const auto& y) { return x.second < y.second; });
  log_warn("{}: roof_type {} but {} of {} detections' codes are of other roof types (most: {}, {}) although the library "
           "has them for {}", file.string(), b.roof_type, other, coded, most->first, most->second, b.roof_type);
}

// The roof stage at plan time (the sequencer needs the detection count): fits the roof, takes
// the roof type and grade it finds where building.toml leaves them out, and on the cloud path its
// components as the detections. No roof: on the cloud path the building fails with the reason;
// with detections given it runs and the finding is said. (It reads the cloud once more, as the
// photo path does.)
void run_roof_stage(BuildingPlan& p, const Library& lib) {
  Cloud cloud;
  try {
    cloud = read_cloud(p.input.cloud);
    if (cloud.points.empty()) throw DataError(p.input.cloud, "the survey cloud holds no usable point");
  } catch (const Error& e) {
    p.error = e.what();
    p.error_code = e.code();
    return;
  }
  const RoofFinding f = find_roof(cloud, roof_finder_settings(lib, p.input.roof_type));
  p.roof = roof_finding_json(f);
  const std::string where = (p.input.dir / kBuildingFile).string();
  if (f.status != RoofFindingStatus::found) {
    if (p.source != DetectSource::cloud) {  // detections given: they still run, without the type or grade
      log_warn("{}: roof stage (for the roof type or grade not given): {}", where, f.reason);
      return;
    }
    p.error = fmt::format("{}: {}", p.input.cloud.string(), f.reason);
    p.error_code = ExitCode::data;
    return;
  }
  p.roof_model = f.fit.model;
  if (!f.fit.warning.empty()) log_warn("{}: {}", where, f.fit.warning);
  for (const auto& a : f.search.anomalies) log_warn("{}: roof stage: {}", where, a);
  if (p.input.roof_type.empty()) {
    p.input.roof_type = f.fit.model.roof_type;
    log_info("{}: roof type {} from the cloud ({})", where, p.input.roof_type, f.fit.reason);
  }
  if (p.input.grade < 0 && f.search.grade >= 0) {
    p.input.grade = f.search.grade;
    log_info("{}: grade {} from the zou shou rows", where, p.input.grade);
  }
  if (p.source != DetectSource::cloud) return;
  p.detections = cloud_detections(f);
  p.cloud_detections = cloud_detections_json(p.detections);
}

}  // namespace

std::string run_config_hash(const RunSettings& st, const Library& lib) {
  nlohmann::ordered_json cfg = {
      {"format", "jishou-run-1"},
      {"seed", st.seed},
      {"crop_margin_fraction", st.crop_margin_fraction},
      {"crop_margin_m", st.crop_margin_m},
      {"centre_slack_fraction", st.centre_slack_fraction},
      {"upright_ridge_beasts", st.upright_ridge_beasts},
      {"mask_ridge_run_in", st.mask_ridge_run_in},
      {"min_inliers_edge", st.min_inliers_edge},
      {"max_proportion_change", st.max_proportion_change},
      {"threshold", st.rule.threshold},
      {"top_n", st.rule.top_n},
      {"preview", st.preview},
      {"ridge_infill", st.ridge_infill.enabled},
      {"consistency",
       {st.consistency.enabled, st.consistency.min_members, st.consistency.min_coverage_ratio,
        st.consistency.max_size_ratio}},
      {"library", sha256_file_hex(lib.dir / kCatalogueFile)}};
  // The CPU path is the default and was never named; another backend's scores differ within its
  // bound, so it is part of the configuration (earlier ledgers of CPU runs still resume).
  if (st.backend != BackendKind::cpu) cfg["backend"] = backend_name(st.backend);
  if (st.detect != DetectSource::automatic) cfg["detect"] = std::string(to_string(st.detect));
  return sha256_hex(cfg.dump());
}

RunPlan plan_run(const RunInputs& inputs, const RunSettings& st, const Library& lib, const std::string& config_hash,
                 Ledger& ledger) {
  RunPlan plan;
  std::size_t seq = 0;
  for (const auto& dir : inputs.buildings) {
    auto p = std::make_unique<BuildingPlan>();
    p->input = load_building(dir);
    p->source = resolve_detect_source(st.detect, p->input);
    const bool from_photos = p->source == DetectSource::photos;
    if (p->source == DetectSource::given) p->detections = read_detections(*p->input.detections);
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
    // The roof stage: the detections from the cloud, or the roof type and grade not given.
    if (p->source == DetectSource::cloud || p->input.roof_type.empty() || p->input.grade < 0) run_roof_stage(*p, lib);
    warn_on_rule_violations(p->input, p->detections, lib);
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
