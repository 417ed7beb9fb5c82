#include "scheduler/photo_input.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <set>

#include "detection/detector.hpp"
#include "detection/image_box_io.hpp"
#include "engine/cloud_io.hpp"
#include "library/atomic_file.hpp"
#include "library/catalogue.hpp"
#include "library/codes.hpp"
#include "library/error.hpp"
#include "library/sha256.hpp"

namespace jishou {
namespace fs = std::filesystem;
using Eigen::Vector3d;

namespace {

nlohmann::json v3(const Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

bool is_code(const std::string& s) {
  try {
    parse_code(s);
    return true;
  } catch (const CodeError&) {
    return false;
  }
}


std::vector<fs::path> camera_files(const BuildingInput& b) {
  std::vector<fs::path> out;
  const fs::path& p = *b.cameras;
  std::error_code ec;
  if (fs::is_directory(p, ec)) {
    for (const char* n : {"cameras.txt", "images.txt", "cameras.bin", "images.bin"})
      if (fs::is_regular_file(p / n, ec)) out.push_back(p / n);
  } else {
    out.push_back(p);
    for (const char* n : {"cameras.txt", "images.txt", "cameras.bin", "images.bin", "list.txt"})
      if (fs::is_regular_file(p.parent_path() / n, ec) && p.parent_path() / n != p) out.push_back(p.parent_path() / n);
  }
  return out;
}

}  // namespace

std::string detection_source(const BuildingInput& b) {
  if (b.images && b.cameras && b.model) return "photos+model";
  if (b.images && b.cameras && b.image_boxes) return "photos+image_boxes";
  return "3d";
}

ImageBoxes detect_images(const fs::path& model_manifest, const fs::path& images_dir, const CameraSet& cameras) {
  Detector detector = Detector::from_manifest(model_manifest);
  ImageBoxes all;
  all.classes = detector.classes();
  for (const ImagePose& im : cameras.images) {
    ImageBoxes one = detector.detect_file(images_dir / im.name, im.name);
    for (auto& box : one.boxes) all.boxes.push_back(std::move(box));
  }
  return all;
}

PhotoDetections detections_from_photos(const BuildingInput& b, const PhotoRegionSettings& st) {
  const std::string source = detection_source(b);
  if (source == "3d") throw UsageError(fmt::format("{}: the building has no photo inputs", b.dir.string()));
  const CameraSet cams = read_cameras(*b.cameras, *b.images);
  const ImageBoxes boxes = source == "photos+model" ? detect_images(*b.model, *b.images, cams) : read_image_boxes(*b.image_boxes);
  const std::string boxes_name = source == "photos+model" ? b.model->string() : b.image_boxes->string();
  // Every boxed photo must be there, with the size its camera says (as stored: EXIF ignored).
  std::set<std::string> boxed;
  for (std::size_t i = 0; i < boxes.boxes.size(); ++i) {
    const ImagePose* im = cams.find(boxes.boxes[i].image);
    if (!im)
      throw DataError(boxes_name, fmt::format("box {}: image '{}' is not in the camera poses {}", i, boxes.boxes[i].image,
                                              b.cameras->string()));
    boxed.insert(im->name);
  }
  for (const auto& name : boxed) {
    const ImagePose& im = *cams.find(name);
    const Camera& cam = cams.camera_of(im);
    const auto [w, h] = stored_image_size(*b.images / name);
    if (w != cam.width || h != cam.height)
      throw DataError(*b.images / name,
                      fmt::format("stored as {}×{} but its camera {} in {} is {}×{} (photos are used as stored; an EXIF "
                                  "orientation is ignored, as COLMAP does)",
                                  w, h, cam.id, b.cameras->string(), cam.width, cam.height));
  }
  const Cloud cloud = read_cloud(b.cloud);
  const PhotoRegions pr = photo_regions(cloud, cams, boxes, st);

  PhotoDetections out;
  nlohmann::ordered_json& rep = out.report;
  rep["source"] = source;
  rep["cameras"] = b.cameras->string();
  rep["boxes_from"] = boxes_name;
  rep["classes"] = boxes.classes;
  rep["photos"] = cams.images.size();
  rep["boxed_photos"] = boxed.size();
  rep["boxes"] = boxes.boxes.size();
  std::size_t with_region = 0;
  nlohmann::ordered_json regions = nlohmann::ordered_json::array();
  for (const BoxRegion& r : pr.regions) {
    const ImageBox& box = boxes.boxes[r.box];
    nlohmann::ordered_json j;
    j["box"] = r.box;
    j["image"] = box.image;
    j["class"] = boxes.classes[std::size_t(box.cls)];
    j["confidence"] = box.confidence;
    j["ok"] = r.ok;
    if (r.ok) {
      ++with_region;
      j["points"] = r.points;
      j["min"] = v3(r.lo);
      j["max"] = v3(r.hi);
    } else {
      j["reason"] = r.reason;
    }
    j["frustum_points"] = r.frustum_points;
    j["visible_points"] = r.visible_points;
    regions.push_back(j);
  }
  rep["boxes_with_region"] = with_region;
  rep["detections"] = nlohmann::json::array();
  for (const PhotoDetection& d : pr.detections) {
    nlohmann::ordered_json j;
    j["id"] = d.id;
    j["boxes"] = d.boxes;
    j["photos"] = d.photos;
    j["min"] = v3(d.lo);
    j["max"] = v3(d.hi);
    nlohmann::ordered_json ranked = nlohmann::ordered_json::array();
    for (const auto& [c, s] : d.ranked) ranked.push_back({boxes.classes[std::size_t(c)], s});
    j["ranked"] = ranked;
    rep["detections"].push_back(j);
    if (d.ranked.empty()) continue;  // only zero scores: nothing to register
    Detection det;
    det.id = d.id;
    auto type = [&](int c, std::string& code, std::string& label) {
      const std::string& l = boxes.classes[std::size_t(c)];
      (is_code(l) ? code : label) = l;
    };
    type(d.ranked[0].first, det.code, det.label);
    det.confidence = d.ranked[0].second;
    for (std::size_t k = 1; k < d.ranked.size(); ++k) {
      Detection::Alternative a;
      type(d.ranked[k].first, a.code, a.label);
      a.confidence = d.ranked[k].second;
      det.alternatives.push_back(a);
    }
    det.region.is_box = true;
    det.region.lo = d.lo;
    det.region.hi = d.hi;
    out.detections.push_back(std::move(det));
  }
  rep["box_regions"] = regions;
  return out;
}

std::string photo_inputs_hash(const BuildingInput& b) {
  const std::string source = detection_source(b);
  if (source == "3d") return "";
  std::string all = source;
  for (const auto& f : camera_files(b)) all += sha256_file_hex(f);
  const fs::path boxes = source == "photos+model" ? *b.model : *b.image_boxes;
  all += sha256_file_hex(boxes);
  // The boxed photos (their sizes are checked; the model path reads their pixels).
  std::set<std::string> names;
  if (source == "photos+image_boxes") {
    for (const auto& box : read_image_boxes(boxes).boxes) names.insert(box.image);
  } else {
    for (const auto& im : read_cameras(*b.cameras, *b.images).images) names.insert(im.name);
  }
  std::error_code ec;
  for (const auto& n : names)
    if (fs::is_regular_file(*b.images / n, ec)) all += n + sha256_file_hex(*b.images / n);
  return sha256_hex(all);
}

nlohmann::ordered_json photo_outputs(const fs::path& dir, const nlohmann::ordered_json& report,
                                     const std::vector<Detection>& detections, const std::vector<ComponentOutcome>& outcomes,
                                     const Library& lib, const MeshLookup& mesh, const OutcomeScorer* scorer) {
  nlohmann::ordered_json full = report;
  std::map<std::string, const ComponentOutcome*> by_id;
  for (const auto& o : outcomes) by_id[o.detection] = &o;
  for (auto& d : full["detections"]) {
    auto it = by_id.find(d["id"].get<std::string>());
    if (it == by_id.end()) continue;
    d["status"] = to_string(it->second->status);
    d["code"] = it->second->code;
  }
  nlohmann::ordered_json s;
  for (const char* k : {"source", "photos", "boxed_photos", "boxes", "boxes_with_region"}) s[k] = report[k];
  s["detections"] = detections.size();
  if (scorer) {
    const nlohmann::ordered_json t = scorer->photos(report, detections, outcomes, lib, mesh);
    if (!t.is_null()) {
      s["truth"] = t;
      full["truth"] = t;
    }
  }
  write_text_atomic(dir / "photo_detections.json", full.dump(1) + "\n");
  return s;
}

}  // namespace jishou
