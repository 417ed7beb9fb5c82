// Inputs of a run: a building folder (building.toml + survey cloud + optional detections, truth,
// images and camera poses) and a complex manifest (complex.toml listing building folders by path
// or glob). Unknown keys, bad values and missing files are errors naming the key or the file.
#pragma once
#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace jishou {

struct Library;

// A 3D region of a detection, full survey coordinates (m): an axis-aligned box or a sphere.
struct Region {
  bool is_box = true;
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();  // box
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();                            // sphere
  double radius = 0;
  // Axis-aligned bounds of the region grown by `margin` on every side.
  std::pair<Eigen::Vector3d, Eigen::Vector3d> bounds(double margin) const;
};

// One detector output: a type (library code or detector class label), its confidence, optional
// alternative types with their confidences, and where it is.
struct Detection {
  std::string id;             // "d12" (unique in the file; default "d<index>")
  std::string code;           // library code, or empty when `label` is given
  std::string label;          // detector class label (catalogue detector_classes(), e.g. "long")
  double confidence = 0;      // in [0, 1]
  struct Alternative {
    std::string code, label;
    double confidence = 0;
  };
  std::vector<Alternative> alternatives;
  Region region;
};

// The detector class label of a library code (its pinyin name for components outside the
// detector's classes, such as tile ends); "" when the library lacks the code.
std::string detector_label(const Library& lib, const std::string& code);

struct BuildingInput {
  std::filesystem::path dir;        // the building folder
  std::string id;                   // the folder name (used for OUT/<id>/)
  std::string name;                 // building.toml name
  std::string roof_type;            // rigid code (DH DG DP SH SA SP SO SG SF)
  int grade = 0;                    // zou shou behind the immortal on each beast ridge
  std::filesystem::path cloud;      // survey cloud file (absolute)
  std::optional<std::filesystem::path> detections;  // detections JSON
  std::optional<std::filesystem::path> truth;       // truth.json of a synthetic building
  std::optional<std::filesystem::path> images;      // photo folder (names as the camera poses give them)
  std::optional<std::filesystem::path> cameras;     // camera poses: COLMAP model folder or file, Bundler .out
  std::optional<std::filesystem::path> image_boxes; // given image boxes (detection/image_box_io.hpp JSON)
  std::optional<std::filesystem::path> model;       // detector model manifest (the detector's)
};

inline constexpr const char* kBuildingFile = "building.toml";

// Reads DIR/building.toml; MissingInput for a missing folder/file, DataError naming the key.
BuildingInput load_building(const std::filesystem::path& dir);

// Reads a detections JSON file ({"detections": [...]}); DataError naming the file, the entry and
// the field. Image boxes ("image_box") are refused with a pointer to the building's image-boxes
// file (building.toml `image_boxes` with `images` and `cameras`), where 2D boxes belong.
std::vector<Detection> read_detections(const std::filesystem::path& file);

// A truth.json component: its code, class and T (template → world, full coordinates).
struct TruthComponent {
  std::string code;
  std::string cls;
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
};
std::vector<TruthComponent> read_truth(const std::filesystem::path& file);

// The building folders a run covers: a folder holding building.toml, or a complex manifest
// (TOML: name, buildings = [paths or globs relative to the manifest]). Sorted as listed (globs
// expand sorted); DataError for an unknown key, a glob matching nothing or duplicate ids.
struct RunInputs {
  std::string name;                         // complex name (or the building's id)
  std::vector<std::filesystem::path> buildings;
};
RunInputs resolve_run_inputs(const std::filesystem::path& manifest_or_dir);

}  // namespace jishou
