// Per-building outputs of a run, each written atomically under OUT/<building-id>/:
// placements.json (every component with status and reason, the ridge-rule check, and the
// accuracy against truth.json when the run was given a scorer), roof.glb (each template once, each placement a node)
// and preview.png (Embree rendering of the scan points and the fitted templates by status).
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

namespace jishou {

// The highest LoD of lod_tolerance_table() whose tolerance `rms_m` meets; 0 when none.
int lod_reached(double rms_m);


// Ridge-rule check: the placed zou shou in rows (3D single linkage: one row per ridge, the upper
// and lower eaves apart, any heading on the site), each ordered from the outer end (farthest from
// `centre` in plan) inwards, checked with check_ridge_row and against the building's grade.
nlohmann::ordered_json ridge_check(const BuildingInput& b, const Library& lib, const std::vector<ComponentOutcome>& comps,
                                   const Eigen::Vector3d& centre);

// glTF 2.0 binary: each template mesh once (template frame), each placed component a node with its
// matrix in a local frame, the root node translated by `offset` (also in the root's extras); with
// `roof_body` (survey coordinates) also the fitted roof as a node "roof".
std::string roof_glb_bytes(const std::string& building_id, const std::vector<ComponentOutcome>& comps,
                           const MeshLookup& mesh, const Eigen::Vector3d& offset, const Mesh* roof_body = nullptr);

// An RGB rendering (width × height) of the scan points (grey) and the fitted templates (placed
// green, rejected red), oblique orthographic view; deterministic.
std::vector<unsigned char> render_preview(const Cloud& scan, const std::vector<ComponentOutcome>& comps,
                                          const MeshLookup& mesh, int width, int height);

}  // namespace jishou
