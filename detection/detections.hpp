// What a detector says is on the roof: Detection (a type and its alternatives with confidences,
// and a 3D region in full survey coordinates), the detections JSON reader, and the detector class
// label of a library code. Every detection source (given file, photos, the cloud) yields these.
#pragma once
#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace jishou {

struct Library;

// A 3D region of a detection, full survey coordinates (m): an axis-aligned box or a sphere.
struct Region {
  bool is_box = true;
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();  // box
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();                            // sphere
  double radius = 0;
  // Survey z of the surface the component stands on (a ridge's top): none of it lies below, so
  // the crop leaves the points under it out. Optional ("floor_z" in the detections JSON).
  std::optional<double> floor_z;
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
  // Where the roof says the template's +x points (survey frame, horizontal unit): outward along
  // its ridge or out of its eave corner — the library's templates face +x that way. Optional.
  std::optional<Eigen::Vector3d> facing;
};

// The detector class label of a library code (its pinyin name for components outside the
// detector's classes, such as tile ends); "" when the library lacks the code.
std::string detector_label(const Library& lib, const std::string& code);

// Reads a detections JSON file ({"detections": [...]}); DataError naming the file, the entry and
// the field. Image boxes ("image_box") are refused with a pointer to the building's image-boxes
// file (building.toml `image_boxes` with `images` and `cameras`), where 2D boxes belong.
std::vector<Detection> read_detections(const std::filesystem::path& file);

}  // namespace jishou
