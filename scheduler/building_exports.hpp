// The deliverables of one building beside placements.json (internal to the run's writer):
// roof.glb, roof.ifc, roof.city.json, placements.csv, report.html with its component pictures,
// viewer.html and preview.png. Made in memory first (the rendering runs in parallel and may be
// cancelled); the caller writes them at once (write_files_atomic).
#pragma once
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/cloud.hpp"
#include "scheduler/component_views.hpp"
#include "scheduler/export_model.hpp"
#include "scheduler/export_settings.hpp"
#include "scheduler/run_plan.hpp"

namespace jishou {

// The folder (in OUT/<id>/) of the report's component pictures.
inline constexpr const char* kReportViewsDir = "report";

// File name in OUT/<id>/ (a picture's under kReportViewsDir/) → its bytes.
using BuildingFiles = std::vector<std::pair<std::string, std::string>>;

// The ExportBuilding of a finished building (its plan, outcomes and the roof found, if any).
struct ExportInputs {
  const BuildingPlan& plan;
  const Cloud* cloud;                       // null when loading failed
  std::span<const ComponentOutcome> components;
  const Library& lib;
  MeshLookup mesh;
  Eigen::Vector3d offset;
  const nlohmann::ordered_json& placements;  // placements.json
  // Called with the fitted components' scene once built, beside the report's views (the preview).
  std::function<void(const FittedScene&)> with_scene;
};

// Every deliverable's bytes, made concurrently (not preview.png and placements.json: the caller
// makes them; `outputs` lists them so the report links them).
BuildingFiles make_building_files(const ExportInputs& in, const ExportSettings& s, std::vector<std::string> outputs);

}  // namespace jishou
