#include "scheduler/export_model.hpp"

#include <algorithm>

#include "engine/similarity.hpp"
#include "library/sha256.hpp"

namespace jishou {

std::vector<std::size_t> placed_instances(const ExportBuilding& b) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < b.components.size(); ++i)
    if (b.components[i].status == ComponentStatus::placed && b.components[i].has_pose) out.push_back(i);
  return out;
}

std::vector<std::size_t> missing_pose(const ExportBuilding& b) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < b.components.size(); ++i)
    if (b.components[i].status == ComponentStatus::placed && !b.components[i].has_pose) out.push_back(i);
  return out;
}

std::vector<std::string> instanced_codes(const ExportBuilding& b) {
  std::vector<std::string> codes;
  for (std::size_t i : placed_instances(b)) codes.push_back(b.components[i].code);
  std::sort(codes.begin(), codes.end());
  codes.erase(std::unique(codes.begin(), codes.end()), codes.end());
  return codes;
}

nlohmann::ordered_json component_attributes(const ExportBuilding& b, const ComponentOutcome& c) {
  const Entry* e = b.lib ? b.lib->find(c.code) : nullptr;
  const bool fit = c.has_pose;
  auto num = [&](double v) { return fit ? nlohmann::json(v) : nlohmann::json(nullptr); };
  nlohmann::ordered_json a;
  a["detection"] = c.detection;
  a["code"] = c.code;
  a["name_hanzi"] = e ? e->names.hanzi : "";
  a["name_pinyin"] = e ? e->names.pinyin : "";
  a["name_english"] = e ? e->names.english : "";
  a["category"] = std::string(to_string(e ? e->category : Category::other));
  a["beast"] = std::string(to_string(e ? e->beast : Beast::none));
  a["lod"] = e ? e->lod : 0;
  a["lod_reached"] = c.lod;
  a["status"] = to_string(c.status);
  a["reason"] = c.reason;
  a["rms_m"] = num(c.rms_m);
  a["coverage"] = num(c.coverage);
  a["scale_x"] = num(c.scale.x());
  a["scale_y"] = num(c.scale.y());
  a["scale_z"] = num(c.scale.z());
  a["confidence"] = c.confidence;
  a["class"] = c.cls;
  return a;
}

TruthVerdict truth_verdict(const ExportBuilding& b, const ComponentOutcome& c) {
  TruthVerdict v;
  if (!b.truth.is_object() || c.status != ComponentStatus::placed) return v;
  auto listed = [&](const char* key) {
    const auto it = b.truth.find(key);
    return it != b.truth.end() && std::find(it->begin(), it->end(), c.detection) != it->end();
  };
  if (const auto e = b.truth.find("placed_errors_m"); e != b.truth.end() && e->contains(c.detection)) {
    v.verdict = "within LoD 300";
    v.error_m = (*e)[c.detection].get<double>();
  } else if (listed("misplaced_detections")) {
    v.verdict = "misplaced";
  } else if (listed("false_placement_detections")) {
    v.verdict = "false placement";
  }
  return v;
}

Eigen::Matrix3d fit_rotation(const ComponentOutcome& c) {
  Eigen::Matrix3d A = c.T.topLeftCorner<3, 3>();
  for (int k = 0; k < 3; ++k)
    if (c.scale(k) > 0) A.col(k) /= c.scale(k);
  return nearest_rotation(A);
}

Eigen::Matrix4d local_transform(const ComponentOutcome& c, const Eigen::Vector3d& offset) {
  Eigen::Matrix4d L = c.T;
  L.topRightCorner<3, 1>() -= offset;
  return L;
}

std::string stable_id_hex(std::string_view key) { return sha256_hex(key).substr(0, 32); }

std::string stable_key(const ExportBuilding& b, std::string_view kind, std::string_view name) {
  std::string k = "jishou/";
  k += b.id;
  k += '/';
  k += kind;
  if (!name.empty()) {
    k += '/';
    k += name;
  }
  return k;
}

}  // namespace jishou
