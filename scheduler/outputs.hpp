// Per-building outputs of a run (the exports are in scheduler/export_*.hpp), under OUT/<building-id>/:
// placements.json (every component with status and reason, the ridge-rule check, and the
// accuracy against truth.json when the run was given a scorer), the ridge-rule check and preview.png
// (Embree rendering of the scan points and the fitted templates by status, legend, scale bar).
#pragma once
#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "detection/outcome.hpp"
#include "engine/cloud.hpp"
#include "library/catalogue.hpp"
#include "scheduler/building_input.hpp"
#include "scheduler/component_views.hpp"

namespace jishou {

// The highest LoD of lod_tolerance_table() whose tolerance `rms_m` meets; 0 when none.
int lod_reached(double rms_m);


// Ridge-rule check: the placed zou shou in rows (3D single linkage: one row per ridge, the upper
// and lower eaves apart, any heading on the site), each ordered from the outer end (farthest from
// `centre` in plan) inwards, checked with check_ridge_row and against the building's grade.
nlohmann::ordered_json ridge_check(const BuildingInput& b, const Library& lib, const std::vector<ComponentOutcome>& comps,
                                   const Eigen::Vector3d& centre);

// What the preview writes over the rendering: a title (ASCII: the image font has no hanzi) and
// marks at survey points — a label for large components, an amber box for skipped detections.
struct PreviewLabels {
  std::string title;
  struct Mark {
    Eigen::Vector3d at;     // survey coordinates
    std::string text;       // "" for no label
    ComponentStatus status = ComponentStatus::placed;
  };
  std::vector<Mark> marks;
};

// An RGB rendering (width × height) of the scan points (grey by height) and the fitted templates
// (placed green, rejected red), oblique orthographic view, with a title band, a legend with the
// counts by status, a scale bar and `labels`' marks; deterministic.
std::vector<unsigned char> render_preview(const Cloud& scan, const std::vector<ComponentOutcome>& comps,
                                          const MeshLookup& mesh, int width, int height, const PreviewLabels& labels = {});
// The same with the fitted components' scene already built (the report's views share it).
std::vector<unsigned char> render_preview(const Cloud& scan, const std::vector<ComponentOutcome>& comps, const FittedScene& fitted,
                                          int width, int height, const PreviewLabels& labels = {});

}  // namespace jishou
