// Photos to cloud: every image box becomes a 3D region of the survey cloud, and the boxes of one
// component seen in several photos are merged into one detection with fused class scores.
//   per box: the cloud points projecting inside it → those visible from the camera (a depth
//   buffer over the box, min-filtered 3×3, depth tolerance relative to depth) → the points near
//   the depth of the box's centre → the largest connected component at a spacing derived from
//   the points and the object's size (drops background and stray points) → its axis-aligned box.
//   across photos: greedy merging by overlap (IoU of the boxes, or each centroid inside the
//   other), never two boxes of the same photo; the merged region is the union of the members'
//   boxes, extended away from the cameras when every photo saw it from about the same side.
//   fused scores: per photo the highest score of each class over its merged boxes (a box without
//   per-class scores counts its confidence for its class and 0 for the others), then the mean
//   over the photos in the merge. The detection's type is the best fused class, its
//   alternatives the next two (the top three) that reach min_alternative.
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "detection/cameras.hpp"
#include "detection/image_box.hpp"
#include "engine/cloud.hpp"

namespace jishou {

struct PhotoRegionSettings {
  double depth_tolerance = 0.02;    // visible when depth ≤ nearest depth × (1 + this) + 0.005 m
  int depth_cells = 48;             // depth-buffer cells across the longer side of a box (at most)
  double points_per_cell = 3;       // … fewer when the box holds few points (cells ≈ points / this)
  double depth_band = 1.2;          // keep points within this × the object's size (from the box) of the centre depth
  double link_factor = 3;           // cluster link distance = this × median neighbour spacing of the points,
  double link_size_fraction = 0.08; // … at least this × the object's size (from the box)
  std::size_t min_points = 20;      // fewer visible clustered points → the box gets no region
  double merge_iou = 0.15;          // merge two regions when their IoU reaches this …
  double behind_fraction = 0.6;     // one-sided views: extend the region behind by this × its lateral size
  double one_side_deg = 50;         // … when all view directions lie within this angle of their mean
  int top_n = 3;                    // classes kept per detection (type + alternatives) …
  double min_alternative = 0.05;    // … an alternative only with at least this fused score (below
                                    //   it the detector gave the class no support, only noise)
};

// One image box taken to the cloud.
struct BoxRegion {
  std::size_t box = 0;              // index into ImageBoxes::boxes
  bool ok = false;
  std::string reason;               // why there is no region (ok = false)
  std::size_t frustum_points = 0;   // cloud points projecting inside the box
  std::size_t visible_points = 0;   // of those, visible (depth buffer)
  std::size_t points = 0;           // in the kept cluster
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();  // cluster box (full coordinates)
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d view = Eigen::Vector3d::UnitZ();  // unit direction camera → centroid
};

// A component after merging across photos.
struct PhotoDetection {
  std::string id;                          // "p000", in order of the first member box
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();  // region (full coordinates)
  std::vector<std::size_t> boxes;          // member boxes (indices into ImageBoxes::boxes), ascending
  std::size_t photos = 0;                  // distinct photos among them
  std::vector<std::pair<int, double>> ranked;  // (class index, fused score) best first, at most top_n
};

struct PhotoRegions {
  std::vector<std::string> classes;        // the boxes' class labels
  std::vector<BoxRegion> regions;          // one per box, in box order
  std::vector<PhotoDetection> detections;
};

// DataError when a box names an image that the camera poses lack (naming box and image). Boxes
// are clipped to their image. Deterministic at any thread count (photos run in parallel).
PhotoRegions photo_regions(const Cloud& cloud, const CameraSet& cameras, const ImageBoxes& boxes,
                           const PhotoRegionSettings& settings = {});

}  // namespace jishou
