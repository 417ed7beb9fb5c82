#include "detection/detections.hpp"
#include "library/json_io.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "library/atomic_file.hpp"
#include "library/catalogue.hpp"
#include "library/codes.hpp"
#include "library/error.hpp"

namespace jishou {
namespace fs = std::filesystem;

std::pair<Eigen::Vector3d, Eigen::Vector3d> Region::bounds(double margin) const {
  const Eigen::Vector3d m = Eigen::Vector3d::Constant(margin);
  if (is_box) return {lo - m, hi + m};
  const Eigen::Vector3d r = Eigen::Vector3d::Constant(radius + margin);
  return {centre - r, centre + r};
}

namespace {

const nlohmann::json& field(const nlohmann::json& j, const char* key, const std::string& where, const fs::path& file) {
  auto it = j.find(key);
  if (it == j.end()) throw DataError(file, fmt::format("{}: missing '{}'", where, key));
  return *it;
}

Eigen::Vector3d vec3(const nlohmann::json& j, const std::string& where, const fs::path& file) {
  if (!j.is_array() || j.size() != 3) throw DataError(file, where + ": must be an array of 3 numbers");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!j[std::size_t(i)].is_number()) throw DataError(file, where + ": must be an array of 3 numbers");
    v(i) = j[std::size_t(i)].get<double>();
    if (!std::isfinite(v(i))) throw DataError(file, where + ": not finite");
  }
  return v;
}

double confidence_of(const nlohmann::json& j, const std::string& where, const fs::path& file) {
  const auto& c = field(j, "confidence", where, file);
  if (!c.is_number()) throw DataError(file, where + ": 'confidence' must be a number");
  const double v = c.get<double>();
  if (!(v >= 0 && v <= 1)) throw DataError(file, fmt::format("{}: confidence {} is outside [0, 1]", where, v));
  return v;
}

// A code or a class label: exactly one of the two keys.
void type_of(const nlohmann::json& j, const std::string& where, const fs::path& file, std::string& code,
             std::string& label) {
  const bool has_code = j.contains("code"), has_class = j.contains("class");
  if (has_code == has_class) throw DataError(file, where + ": give exactly one of 'code' or 'class'");
  if (has_code) {
    if (!j["code"].is_string()) throw DataError(file, where + ": 'code' must be a string");
    code = j["code"].get<std::string>();
    try {
      parse_code(code);
    } catch (const CodeError& e) {
      throw DataError(file, fmt::format("{}: {}", where, e.what()));
    }
  } else {
    if (!j["class"].is_string()) throw DataError(file, where + ": 'class' must be a string");
    label = j["class"].get<std::string>();
    bool known = false;
    for (const auto& c : detector_classes()) known = known || label == c.label;
    for (const char* n : slot_component_names()) known = known || label == n;
    if (!known)
      throw DataError(file, fmt::format("{}: unknown detector class '{}' (nor a slot component: {})", where, label,
                                        fmt::join(slot_component_names(), " ")));
  }
}

}  // namespace

std::vector<Detection> read_detections(const fs::path& file) {
  nlohmann::json j = read_json_file(file);
  if (!j.is_object() || !j.contains("detections") || !j["detections"].is_array())
    throw DataError(file, "expected an object with a 'detections' array");
  for (const auto& [k, v] : j.items()) {
    (void)v;
    if (k != "detections" && k != "detector") throw DataError(file, fmt::format("unknown key '{}'", k));
  }
  std::vector<Detection> out;
  std::set<std::string> ids;
  std::size_t i = 0;
  for (const auto& d : j["detections"]) {
    const std::string where = fmt::format("detection {}", i);
    if (!d.is_object()) throw DataError(file, where + ": must be an object");
    static const std::set<std::string> known = {"id", "code", "class", "confidence", "alternatives",
                                                "box", "sphere", "image_box", "facing", "floor_z"};
    for (const auto& [k, v] : d.items()) {
      (void)v;
      if (!known.count(k)) throw DataError(file, fmt::format("{}: unknown key '{}'", where, k));
    }
    if (d.contains("image_box"))
      throw DataError(file, where + ": image boxes ('image_box') belong in the building's image-boxes file (building.toml "
                                    "'image_boxes', with 'images' and 'cameras'); give a 3D 'box' or 'sphere' here");
    Detection det;
    det.id = fmt::format("d{}", i);
    if (d.contains("id")) {
      if (!d["id"].is_string() || d["id"].get<std::string>().empty())
        throw DataError(file, where + ": 'id' must be a non-empty string");
      det.id = d["id"].get<std::string>();
    }
    if (!ids.insert(det.id).second) throw DataError(file, fmt::format("{}: duplicate id '{}'", where, det.id));
    type_of(d, where, file, det.code, det.label);
    det.confidence = confidence_of(d, where, file);
    if (d.contains("alternatives")) {
      if (!d["alternatives"].is_array()) throw DataError(file, where + ": 'alternatives' must be an array");
      std::size_t a = 0;
      for (const auto& alt : d["alternatives"]) {
        const std::string w = fmt::format("{} alternative {}", where, a++);
        if (!alt.is_object()) throw DataError(file, w + ": must be an object");
        for (const auto& [k, v] : alt.items()) {
          (void)v;
          if (k != "code" && k != "class" && k != "confidence") throw DataError(file, fmt::format("{}: unknown key '{}'", w, k));
        }
        Detection::Alternative al;
        type_of(alt, w, file, al.code, al.label);
        al.confidence = confidence_of(alt, w, file);
        det.alternatives.push_back(al);
      }
    }
    const bool has_box = d.contains("box"), has_sphere = d.contains("sphere");
    if (has_box == has_sphere) throw DataError(file, where + ": give exactly one region, 'box' or 'sphere'");
    if (has_box) {
      const auto& b = d["box"];
      if (!b.is_object()) throw DataError(file, where + ": 'box' must be an object with 'min' and 'max'");
      det.region.is_box = true;
      det.region.lo = vec3(field(b, "min", where + " box", file), where + " box min", file);
      det.region.hi = vec3(field(b, "max", where + " box", file), where + " box max", file);
      if (!(det.region.lo.array() <= det.region.hi.array()).all())
        throw DataError(file, where + ": box min exceeds max");
      const Eigen::Vector3d ext = det.region.hi - det.region.lo;
      if (ext.maxCoeff() > 50) throw DataError(file, where + ": box larger than 50 m");
    } else {
      const auto& s = d["sphere"];
      if (!s.is_object()) throw DataError(file, where + ": 'sphere' must be an object with 'centre' and 'radius'");
      det.region.is_box = false;
      det.region.centre = vec3(field(s, "centre", where + " sphere", file), where + " sphere centre", file);
      const auto& r = field(s, "radius", where + " sphere", file);
      if (!r.is_number() || !(r.get<double>() > 0 && r.get<double>() <= 25))
        throw DataError(file, where + ": sphere radius must be a number in (0, 25] m");
      det.region.radius = r.get<double>();
    }
    if (d.contains("floor_z")) {
      const auto& z = d["floor_z"];
      const double top = det.region.bounds(0).second.z();
      if (!z.is_number() || !std::isfinite(z.get<double>()) || !(z.get<double>() < top))
        throw DataError(file, fmt::format("{}: 'floor_z' must be a number (survey z, m) below the region's top ({:.3f})", where, top));
      det.region.floor_z = z.get<double>();
    }
    if (d.contains("facing")) {
      Eigen::Vector3d f = vec3(d["facing"], where + " facing", file);
      f.z() = 0;
      if (!(f.norm() > 1e-6)) throw DataError(file, where + ": 'facing' must have a horizontal part");
      det.facing = f.normalized();
    }
    out.push_back(std::move(det));
    ++i;
  }
  return out;
}

std::string detector_label(const Library& lib, const std::string& code) {
  const Entry* e = lib.find(code);
  if (!e) return "";
  if (e->category != Category::other)
    for (const auto& dc : detector_classes())
      if (dc.category == e->category && dc.beast == e->beast) return dc.label;
  return e->names.pinyin;
}

}  // namespace jishou
