// Inputs of a run: a building folder (building.toml + survey cloud + optional detections, truth,
// images and camera poses) and a complex manifest (complex.toml listing building folders by path
// or glob). Unknown keys, bad values and missing files are errors naming the key or the file.
#pragma once
#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "detection/detections.hpp"

namespace jishou {

struct BuildingInput {
  std::filesystem::path dir;        // the building folder
  std::string id;                   // the folder name (used for OUT/<id>/)
  std::string name;                 // building.toml name
  std::string roof_type;            // rigid code (DH DG DP SH SA SP SO SG SF); "" not given (the roof fit says)
  int grade = -1;                   // zou shou behind the immortal on each beast ridge; −1 not given
  std::filesystem::path cloud;      // survey cloud file (absolute)
  std::optional<std::filesystem::path> detections;  // detections JSON
  std::optional<std::filesystem::path> truth;       // truth.json of a synthetic building
  std::optional<std::filesystem::path> images;      // photo folder (names as the camera poses give them)
  std::optional<std::filesystem::path> cameras;     // camera poses: COLMAP model folder or file, Bundler .out
  std::optional<std::filesystem::path> image_boxes; // given image boxes (detection/image_box_io.hpp JSON)
  std::optional<std::filesystem::path> model;       // detector model manifest (the detector's)
  std::string crs;                  // "EPSG:<n>": the survey's reference system (IFC, CityJSON); "" none
};

// Largest number of digits of an EPSG code (the registry's codes run to six).
inline constexpr std::size_t kEpsgMaxDigits = 6;
// True for "EPSG:<n>" with n a positive whole number of at most kEpsgMaxDigits digits, no leading 0.
bool is_epsg_code(std::string_view text);

inline constexpr const char* kBuildingFile = "building.toml";

// Reads DIR/building.toml; MissingInput for a missing folder/file, DataError naming the key.
BuildingInput load_building(const std::filesystem::path& dir);

// The building folders a run covers: a folder holding building.toml, or a complex manifest
// (TOML: name, buildings = [paths or globs relative to the manifest]). Sorted as listed (globs
// expand sorted); DataError for an unknown key, a glob matching nothing or duplicate ids.
struct RunInputs {
  std::string name;                         // complex name (or the building's id)
  std::vector<std::filesystem::path> buildings;
};
RunInputs resolve_run_inputs(const std::filesystem::path& manifest_or_dir);

}  // namespace jishou
