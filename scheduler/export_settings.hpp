// Which deliverables a run writes beside placements.json (RunSettings::exports; the CLI's flags).
// Outputs only: none changes a fit or a verdict.
#pragma once
#include <cstddef>
#include <memory>

#include "scheduler/export_viewer.hpp"

namespace jishou {

struct ExportSettings {
  bool ifc = true;                 // roof.ifc
  bool ifc_baked = false;          // roof.ifc with each instance's mesh instead of mapped items (--ifc-baked)
  bool cityjson = true;            // roof.city.json (and the complex's OUT/roof.city.json)
  bool csv = true;                 // placements.csv
  bool report = true;              // report.html, its pictures in report/ (and the complex's OUT/report.html)
  bool viewer = true;              // viewer.html (needs the web assets: scripts/setup.sh)
  bool glb_scan = false;           // the scan as points in roof.glb (--glb-scan)
  std::size_t glb_scan_points = 250000;  // … decimated to at most this many
  std::shared_ptr<const ViewerAssets> viewer_assets;  // loaded once per run (run_buildings) when `viewer`
};

}  // namespace jishou
