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

nlohmann::ordered_json photo_outputs(const fs::path& dir, const BuildingInput& b, const nlohmann::ordered_json& report,
                                     const std::vector<Detection>& detections, const std::vector<TruthComponent>& truth,
                                     const std::vector<ComponentOutcome>& outcomes, const Library& lib,
                                     const MeshLookup& mesh) {
  nlohmann::ordered_json full = report;
  std::map<std::string, const ComponentOutcome*> by_id;
  for (const auto& o : outcomes) by_id[o.detection] = &o;
  for (auto& d : full["detections"]) {
    auto it = by_id.find(d["id"].get<std::string>());
    if (it == by_id.end()) continue;
    d["status"] = it->second->status;
    d["code"] = it->second->code;
  }
  nlohmann::ordered_json s;
  for (const char* k : {"source", "photos", "boxed_photos", "boxes", "boxes_with_region"}) s[k] = report[k];
  s["detections"] = detections.size();
  if (!truth.empty()) {
    // The true components' centres (centre of the template's box, placed by T).
    std::vector<Vector3d> centre(truth.size());
    for (std::size_t i = 0; i < truth.size(); ++i) {
      const Mesh& m = mesh(truth[i].code);
      const auto [lo, hi] = m.local_bounds();
      const Vector3d c = m.origin + 0.5 * (lo + hi).cast<double>();
      centre[i] = truth[i].T.topLeftCorner<3, 3>() * c + truth[i].T.topRightCorner<3, 1>();
    }
    std::set<std::string> classes;
    for (const auto& c : report["classes"]) classes.insert(c.get<std::string>());
    int boxed_classes = 0, covered = 0, empty_regions = 0, placed_matched = 0, wrong_placed = 0, wrong_with_true_in_top = 0;
    std::vector<bool> cov(truth.size(), false);
    for (std::size_t k = 0; k < detections.size(); ++k) {
      const Detection& d = detections[k];
      int best = -1;
      double best_dist = 1e300;
      const Vector3d mid = 0.5 * (d.region.lo + d.region.hi);
      for (std::size_t i = 0; i < truth.size(); ++i)
        if ((centre[i].array() >= d.region.lo.array()).all() && (centre[i].array() <= d.region.hi.array()).all()) {
          cov[i] = true;
          if ((centre[i] - mid).norm() < best_dist) best_dist = (centre[i] - mid).norm(), best = int(i);
        }
      if (best < 0) {
        ++empty_regions;
        continue;
      }
      auto it = by_id.find(d.id);
      if (it == by_id.end() || it->second->status != "placed") continue;
      ++placed_matched;
      const std::string& true_cls = truth[std::size_t(best)].cls;
      std::set<std::string> top{d.code.empty() ? d.label : detector_label(lib, d.code)};
      for (const auto& a : d.alternatives) top.insert(a.code.empty() ? a.label : detector_label(lib, a.code));
      if (it->second->cls != true_cls) {
        ++wrong_placed;
        if (top.count(true_cls)) ++wrong_with_true_in_top;
      }
    }
    for (std::size_t i = 0; i < truth.size(); ++i)
      if (classes.count(truth[i].cls)) {
        ++boxed_classes;
        covered += cov[i] ? 1 : 0;
      }
    nlohmann::ordered_json t;
    t["truth_components_of_box_classes"] = boxed_classes;
    t["covered_by_a_region"] = covered;
    t["regions_without_truth"] = empty_regions;
    t["placed_on_truth"] = placed_matched;
    t["placed_wrong_class"] = wrong_placed;
    t["placed_wrong_class_true_in_top3"] = wrong_with_true_in_top;
    // The exact goals, when truth.json maps the boxes to their components.
    const nlohmann::json tj = nlohmann::json::parse(read_file(*b.truth));
    if (tj.contains("image_boxes") && tj["image_boxes"].is_array() && tj["image_boxes"].size() == report["boxes"].get<std::size_t>()) {
      const std::vector<int> box_truth = tj["image_boxes"].get<std::vector<int>>();
      std::map<std::size_t, std::size_t> det_of_box;
      for (std::size_t d = 0; d < report["detections"].size(); ++d)
        for (const auto& x : report["detections"][d]["boxes"]) det_of_box[x.get<std::size_t>()] = d;
      std::map<int, std::map<std::size_t, int>> votes;
      std::set<int> boxed;
      for (std::size_t x = 0; x < box_truth.size(); ++x) {
        if (box_truth[x] < 0 || box_truth[x] >= int(truth.size())) continue;
        boxed.insert(box_truth[x]);
        if (det_of_box.count(x)) ++votes[box_truth[x]][det_of_box[x]];
      }
      int contained = 0, placed = 0, wrong_top3 = 0;
      for (int ti : boxed) {
        if (!votes.count(ti)) continue;
        std::size_t best = 0;
        int most = -1;
        for (const auto& [d, n] : votes[ti])
          if (n > most) most = n, best = d;
        const auto& dj = report["detections"][best];
        const Vector3d& c = centre[std::size_t(ti)];
        bool in = true;
        for (int a = 0; a < 3; ++a) in = in && c(a) >= dj["min"][a].get<double>() && c(a) <= dj["max"][a].get<double>();
        contained += in ? 1 : 0;
        auto it = by_id.find(dj["id"].get<std::string>());
        if (it == by_id.end() || it->second->status != "placed") continue;
        ++placed;
        std::set<std::string> top;
        for (const auto& r : dj["ranked"]) top.insert(r[0].get<std::string>());
        const std::string& tc = truth[std::size_t(ti)].cls;
        if (it->second->cls != tc && top.count(tc)) ++wrong_top3;
      }
      t["goals"] = {{"boxed_components", boxed.size()},
                    {"region_contains_true_component", contained},
                    {"fraction_contained", boxed.empty() ? 0.0 : double(contained) / double(boxed.size())},
                    {"placed", placed},
                    {"wrong_type_placed_true_in_top3", wrong_top3}};
    }
    s["truth"] = t;
    full["truth"] = t;
  }
  write_text_atomic(dir / "photo_detections.json", full.dump(1) + "\n");
  return s;
}

}  // namespace jishou
