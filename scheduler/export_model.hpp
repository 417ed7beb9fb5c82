// What every deliverable of one building shares (IFC4, CityJSON, glTF, placements.csv, the
// report): the building's identity and survey frame, its components with their library entries,
// the fitted roof body; the attribute row of a component, stable ids, the placed instances.
#pragma once
#include <Eigen/Core>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "detection/outcome.hpp"
#include "library/catalogue.hpp"

namespace jishou {

// A ridge of the fitted roof: its kind ("main", "hip", …, roof/roof_model.hpp) and crest line.
struct ExportRidge {
  std::string kind;
  std::vector<Eigen::Vector3d> points;  // survey coordinates, ≥ 2
};

struct ExportBuilding {
  std::string id;                      // OUT/<id>/ (the building folder's name)
  std::string name;                    // building.toml name: any text (quotes, newlines, hanzi)
  std::string roof_type;               // rigid code, "" when neither given nor found
  int grade = -1;                      // zou shou behind the immortal; −1 unknown
  std::string crs;                     // "EPSG:<n>" from building.toml, "" for none
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // survey offset (whole m): local = survey − offset
  std::span<const ComponentOutcome> components;      // in detection order
  const Library* lib = nullptr;
  MeshLookup mesh;                     // template mesh of a code (template frame, metres)
  const Mesh* roof_body = nullptr;     // fitted roof (survey coordinates), null when none
  std::string roof_form;               // "hip", "gable", "gable_hip", "pyramid"; "" without a fitted roof
  std::vector<ExportRidge> ridges;     // the fitted roof's ridges (empty without one)
  nlohmann::json truth;                // placements.json "accuracy" (a synthetic building's truth), null without
};

// A placed component against the truth (when the building has one): "within LoD 300" with its
// error, "misplaced", "false placement"; verdict "" (error NaN) without truth or when not placed.
struct TruthVerdict {
  std::string verdict;
  double error_m = std::numeric_limits<double>::quiet_NaN();
};
TruthVerdict truth_verdict(const ExportBuilding& b, const ComponentOutcome& c);

// The components drawn as geometry: placed with a pose, in detection order (indices into
// components). A placed component without a pose is left out (and said by missing_pose()).
std::vector<std::size_t> placed_instances(const ExportBuilding& b);
// Placed components that carry no pose (inconsistent input, e.g. an edited ledger): their indices.
std::vector<std::size_t> missing_pose(const ExportBuilding& b);
// The sorted distinct codes of placed_instances(): each becomes one template / representation.
std::vector<std::string> instanced_codes(const ExportBuilding& b);

// The fields of one component that every deliverable carries, in this order: detection, code,
// name_hanzi, name_pinyin, name_english, category, beast, lod (the entry's), lod_reached, status,
// reason, rms_m, coverage, scale_x, scale_y, scale_z, confidence, class. Numbers null when the
// component has no fit; names "" when the library lacks the code.
nlohmann::ordered_json component_attributes(const ExportBuilding& b, const ComponentOutcome& c);

// The rotation of a fit (T's linear part over its per-axis scale, made orthonormal).
Eigen::Matrix3d fit_rotation(const ComponentOutcome& c);
// T with the survey offset taken off its translation (template → local frame).
Eigen::Matrix4d local_transform(const ComponentOutcome& c, const Eigen::Vector3d& offset);

// 128 bits from SHA-256 of `key` (32 lower-case hex digits): the same key, the same id, every run.
std::string stable_id_hex(std::string_view key);
// The key of a building's element, e.g. stable_key(b, "component", c.detection).
std::string stable_key(const ExportBuilding& b, std::string_view kind, std::string_view name = {});

}  // namespace jishou
