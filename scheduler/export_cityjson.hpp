// The CityJSON 2.0 deliverable: a Building (roof body as a RoofSurface MultiSurface) with one
// BuildingInstallation per placed component, drawn as a GeometryInstance of its code's template.
// Vertices are integers in millimetres: real = vertex × 0.001 + translate (translate = the offset).
#pragma once
#include <span>
#include <string>

#include <nlohmann/json.hpp>

#include "scheduler/export_model.hpp"

namespace jishou {

// One building's CityJSON 2.0 document (OUT/<id>/roof.city.json). DataError on a malformed crs, a
// template face index out of range, a template without a surface, or two components with one id.
nlohmann::ordered_json cityjson_building(const ExportBuilding& b);
// The same document as its text, written without building the whole JSON tree (what the run writes).
std::string cityjson_building_text(const ExportBuilding& b);

// A complex-wide document: every building's city objects in one file (OUT/roof.city.json), vertices
// against the first building's offset; all must share one crs (or none) — DataError otherwise naming
// the buildings.
nlohmann::ordered_json cityjson_complex(std::span<const ExportBuilding> buildings, const std::string& complex_name);

}  // namespace jishou
