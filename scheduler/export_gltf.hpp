// roof.glb: glTF 2.0 binary of one building, y-up as glTF requires — a root node "jishou" turns
// the z-up survey frame; beneath it metres in the local frame (survey − survey_offset, in the
// root's extras). Groups "components" (each placed or rejected fit a node with its matrix, its
// template mesh with normals shared by code and status, extras = component_attributes), "roof"
// (the fitted body) and, on request, "scan" (the decimated cloud as points coloured by height).
#pragma once
#include <cstddef>
#include <string>

#include "engine/cloud.hpp"
#include "scheduler/export_model.hpp"

namespace jishou {

struct GltfSettings {
  const Cloud* scan = nullptr;             // the survey cloud for the "scan" group (null: none)
  std::size_t scan_max_points = 250000;    // the scan decimated to at most this many points (every k-th)
};

// The GLB bytes (deterministic: the same building gives the same bytes).
std::string roof_glb(const ExportBuilding& b, const GltfSettings& s = {});

}  // namespace jishou
