// Synthetic photos of a synthetic building (`jishou synth --photos`), internal to synth.cpp:
// shaded Embree renderings (JPEG, OpenImageIO) from a ring of overview cameras and close views
// of every component, their COLMAP text poses, and image boxes made from the projected truth
// (each component's visible pixels), with misses, low confidences, confused classes and false
// positives mixed in like the 3D detector simulation.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "library/mesh.hpp"

namespace jishou {

struct SynthPhotoComponent {
  std::string label;                 // detector class label; empty: not a detector class (no boxes)
  std::uint32_t face_begin = 0, face_end = 0;  // its faces in the scene mesh
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();  // building-local box
  bool eave = false;
  Eigen::Vector3d outward = Eigen::Vector3d::UnitX();
};

struct SynthPhotoSettings {
  std::uint64_t seed = 1;
  int width = 800, height = 600;     // every photo
  double focal = 700;                // close views, pixels
  int ring = 8;                      // overview photos around the building
  double min_box_pixels = 150;       // visible pixels a component needs to get a box
  double miss_rate = 0.02;           // components never boxed
  double box_miss_rate = 0.1;        // single boxes left out
  double low_confidence_rate = 0.12, wrong_class_rate = 0.06;  // per component, in every photo
  int false_positives = 2;           // boxes on bare roof
};

struct SynthPhotoReport {
  std::size_t photos = 0, boxes = 0;
  std::vector<int> box_truth;        // per box: the component index, −1 for a false positive
};

// Writes DIR/images/IMG_NNNN.jpg, DIR/sparse/{cameras,images}.txt and DIR/image_boxes.json.
// `scene` is in the building-local frame; `origin` is its full survey position.
SynthPhotoReport write_synth_photos(const Mesh& scene, const std::vector<SynthPhotoComponent>& comps,
                                    const Eigen::Vector3d& origin, const Eigen::Vector3d& extent,
                                    const SynthPhotoSettings& settings, const std::filesystem::path& dir);

}  // namespace jishou
