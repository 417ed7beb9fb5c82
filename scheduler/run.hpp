// `jishou run`: the oneTBB flow graph over buildings and their components.
//   input_node (buildings in order) → limiter_node (buildings in flight) → load (cloud, detections)
//   → queue_node → limiter_node (components in flight) → compute (crop → confidence rule →
//   template models cached per code and density → register → accept) → sequencer_node (global
//   order) → serial writer (ledger row per component; per building placements.json, roof.glb,
//   preview.png, then the building marked done).
// Node bodies turn exceptions into status rows; a cancel flag (SIGINT/SIGTERM in the CLI) cancels
// the graph's task_group_context and leaves the ledger consistent for --resume.
#pragma once
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "detection/outcome.hpp"
#include "detection/confidence_rule.hpp"
#include "engine/acceptance.hpp"
#include "engine/backend.hpp"
#include "scheduler/building_input.hpp"
#include "scheduler/cloud_detections.hpp"
#include "scheduler/consistency.hpp"
#include "scheduler/export_settings.hpp"
#include "scheduler/size_grade.hpp"
#include "scheduler/ridge_infill.hpp"

namespace jishou {

struct RunProgress {
  std::size_t buildings_done = 0, buildings_total = 0;
  std::size_t components_done = 0, components_total = 0;
  double seconds = 0;
  std::string last_building;  // set when a building has just finished
};

struct RunSettings {
  std::filesystem::path out;
  std::filesystem::path ledger_dir;  // where ledger.sqlite lives; empty: `out` (a cluster task: node-local scratch)
  std::filesystem::path library;  // the template library folder (required)
  int threads = 0;                 // 0 = granted_cpus()
  bool resume = false;             // continue the ledger in `out`
  bool force = false;              // write into a non-empty `out` that holds no run of ours
  std::uint64_t seed = 1;
  double crop_margin_fraction = 0.2;  // crop = region grown by this × its largest extent …
  double crop_margin_m = 0.05;        // … plus this (m)
  double max_proportion_change = 0.25;  // a fit may change a proportion rule's ratio by at most this factor
  double centre_slack_fraction = 0.25;  // the fit's centre must stay in the region grown by this × its largest extent
  bool upright_ridge_beasts = true;     // wen, chui and zou shou fitted standing level, turning only about z
  bool mask_ridge_run_in = true;        // a wen shou's crop without the ridge running into its mouth (roof/ridge_run_in.hpp)
  double min_inliers_edge = 15;         // scan points a tile end's or finial's fit needs (the ridge beasts: AcceptanceSettings's 30)
  ConfidenceRuleSettings rule;
  RidgeInfillSettings ridge_infill;  // zou shou the detector missed, inferred from the ridge row rule
  SizeGradeSettings size_grade;      // one size grade per building: rejected or off-grade fits refitted at it
  ConsistencySettings consistency;   // a building's placements checked against each other (support, size)
  BackendKind backend = BackendKind::cpu;  // FPFH, matching and scoring: cpu, opencl or automatic
  DetectSource detect = DetectSource::automatic;  // where detections come from (scheduler/cloud_detections.hpp)
  OutcomeScorerFactory scorer;       // scores buildings that have truth.json (synth/truth_scoring.hpp); empty: none
  int buildings_in_flight = 2;     // limiter: buildings loaded at once (memory bound)
  int components_in_flight = 0;    // limiter: components registering at once; 0 = 2 × threads
  double template_cache_mb = 64;   // template models held at most (MB; least recently used dropped, rebuilt
                                   // identically when needed again); 0 = unbounded
  bool preview = true;             // write preview.png
  ExportSettings exports;          // roof.ifc, roof.city.json, placements.csv, report.html, viewer.html, roof.glb's scan
  std::string command;             // recorded in the ledger's runs table
  const std::atomic<bool>* cancel = nullptr;              // set to stop (checked every 50 ms)
  std::function<void(const RunProgress&)> progress;       // called from the writer (one thread)
};

// Runs every building of `inputs`; returns the summary (also the CLI's --json), whose
// "failed_buildings" lists each building that could not be loaded with its error and exit class
// (run_exit_code). Throws UsageError when `out` already has a ledger and !resume; input errors
// name the file.
nlohmann::ordered_json run_buildings(const RunInputs& inputs, const RunSettings& settings);

// The exit status a run's summary calls for: 0 when no building failed; 75 when every failed
// building failed for a retryable reason; else the first other failure's code (65 bad input).
int run_exit_code(const nlohmann::ordered_json& summary);

// Summary of a run folder from its ledger (`jishou status`), with "failed_buildings" as above.
nlohmann::ordered_json run_status(const std::filesystem::path& out);

}  // namespace jishou
