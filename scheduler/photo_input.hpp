// The photo path of a run: a building with photos (building.toml `images` + `cameras`) and either
// a detector model (`model`, a model manifest) or given image boxes (`image_boxes`) gets its
// detections from the photos (detection/photo_regions.hpp) instead of its 3D detections file.
// Priority: photos + model, then photos + image boxes, then the 3D detections.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "detection/cameras.hpp"
#include "detection/image_box.hpp"
#include "detection/photo_regions.hpp"
#include "engine/cloud.hpp"
#include "scheduler/building_input.hpp"
#include "scheduler/outputs.hpp"

namespace jishou {

// Which source a building's detections come from: "photos+model", "photos+image_boxes" or "3d".
std::string detection_source(const BuildingInput& b);

// The model path: the YOLOv3 detector of the manifest (detection/detector.hpp) run on every photo
// the poses name, boxes concatenated in the poses' order (errors name the manifest or the photo).
ImageBoxes detect_images(const std::filesystem::path& model_manifest, const std::filesystem::path& images_dir,
                         const CameraSet& cameras);

struct PhotoDetections {
  std::vector<Detection> detections;   // one per merged component, ids "p000"…
  nlohmann::ordered_json report;       // source, counts, per-detection members (photo_detections.json)
};

// Reads the cameras and the boxes (or runs the detector), checks every boxed photo against its
// camera (stored size = camera size: a photo rotated by its EXIF orientation is refused, as
// COLMAP ignores that tag), loads the cloud and takes the boxes to 3D regions. A class label that
// is a library code becomes the detection's code. Errors name the file.
PhotoDetections detections_from_photos(const BuildingInput& b, const PhotoRegionSettings& settings = {});

// SHA-256 over the photo inputs (cameras files, image boxes, model manifest, boxed photos); empty
// when the building takes the 3D path. Goes into the building's input hash (resume).
std::string photo_inputs_hash(const BuildingInput& b);

// Writes DIR/photo_detections.json (the report plus the outcome of each detection) and returns
// the summary for placements.json: source, photos, boxes and detections; with a scorer, also its
// "truth" report (synth/truth_scoring.hpp: regions against the true components, the type check).
nlohmann::ordered_json photo_outputs(const std::filesystem::path& dir, const nlohmann::ordered_json& report,
                                     const std::vector<Detection>& detections,
                                     const std::vector<ComponentOutcome>& outcomes, const Library& lib,
                                     const MeshLookup& mesh, const OutcomeScorer* scorer);

}  // namespace jishou
