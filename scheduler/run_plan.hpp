// Planning a run (internal to scheduler/run.cpp): the configuration hash of everything that
// changes results, and per building its inputs, detections (given, from photos, plus the ridge
// rule's), the truth scorer, the input hash and what an earlier run with the same inputs and
// configuration already finished (resume). Buildings finished earlier are not planned again.
#pragma once
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "detection/outcome.hpp"
#include "library/error.hpp"
#include "roof/roof_model.hpp"
#include "scheduler/building_input.hpp"
#include "scheduler/ledger.hpp"
#include "scheduler/run.hpp"

namespace jishou {

struct BuildingPlan {
  BuildingInput input;
  std::vector<Detection> detections;
  std::shared_ptr<const OutcomeScorer> scorer;  // set when the run scores truth.json (synthetic buildings)
  nlohmann::ordered_json photos;         // the photo path's report (null on the 3D path)
  DetectSource source = DetectSource::given;  // where the detections came from
  nlohmann::ordered_json roof;           // the roof stage's roof.json (null when it did not run)
  std::optional<RoofModel> roof_model;   // the fitted roof (when found): its body goes into roof.glb
  nlohmann::ordered_json cloud_detections;  // its detections (null unless source is cloud)
  std::string error;                     // the building fails with this (no roof found, …)
  ExitCode error_code = ExitCode::ok;
  std::string input_hash;
  std::map<int, ComponentOutcome> done;  // finished in an earlier run (resume)
  std::size_t seq0 = 0;                  // first global sequence number (detections, then the end marker)
};

struct RunPlan {
  std::vector<std::unique_ptr<BuildingPlan>> buildings;   // to run, in input order
  std::vector<nlohmann::ordered_json> finished_summaries; // buildings finished by an earlier run
  std::size_t components_total = 0;
};

// SHA-256 of the settings that change results (not the thread count) and the library catalogue.
std::string run_config_hash(const RunSettings& st, const Library& lib);

// Plans every building of `inputs` and records the plan in the ledger (errors name the file).
RunPlan plan_run(const RunInputs& inputs, const RunSettings& st, const Library& lib, const std::string& config_hash,
                 Ledger& ledger);

}  // namespace jishou
