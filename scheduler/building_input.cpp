#include "scheduler/building_input.hpp"

#include <fmt/format.h>
#include <glob.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <toml++/toml.h>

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

toml::table parse_toml(const fs::path& file) {
  const std::string text = read_file(file);
  try {
    return toml::parse(text, file.string());
  } catch (const toml::parse_error& e) {
    throw DataError(file, fmt::format("line {}: {}", e.source().begin.line, e.description()));
  }
}

std::string get_string(const toml::table& t, const fs::path& file, const char* key, bool required) {
  const toml::node* n = t.get(key);
  if (!n) {
    if (required) throw DataError(file, fmt::format("missing key '{}'", key));
    return {};
  }
  const auto v = n->value<std::string>();
  if (!n->is_string() || !v) throw DataError(file, fmt::format("key '{}' must be a string", key));
  if (v->empty()) throw DataError(file, fmt::format("key '{}' is empty", key));
  return *v;
}

fs::path existing_file(const fs::path& base, const std::string& rel, const fs::path& file, const char* key,
                       bool folder = false) {
  const fs::path p = fs::path(rel).is_absolute() ? fs::path(rel) : base / rel;
  std::error_code ec;
  if (!fs::exists(p, ec))
    throw MissingInput(p, fmt::format("not found ({} '{}' in {})", key, rel, file.string()));
  if (folder ? !fs::is_directory(p, ec) : !fs::is_regular_file(p, ec))
    throw DataError(file, fmt::format("key '{}': {} is not a {}", key, p.string(), folder ? "folder" : "file"));
  return p;
}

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
    if (!known) throw DataError(file, fmt::format("{}: unknown detector class '{}'", where, label));
  }
}

}  // namespace

BuildingInput load_building(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw MissingInput(dir, "not a building folder");
  const fs::path file = dir / kBuildingFile;
  if (!fs::exists(file, ec)) throw MissingInput(file, "not found (a building folder holds building.toml)");
  const toml::table t = parse_toml(file);
  static const std::set<std::string> known = {"name", "roof_type", "grade", "cloud", "detections",
                                              "truth", "images", "cameras", "image_boxes", "model"};
  for (const auto& [k, v] : t) {
    (void)v;
    if (!known.count(std::string(k.str())))
      throw DataError(file, fmt::format("unknown key '{}' (known: name roof_type grade cloud detections truth images "
                                        "cameras image_boxes model)", k.str()));
  }
  BuildingInput b;
  b.dir = fs::absolute(dir).lexically_normal();
  b.id = b.dir.filename().string();
  if (b.id.empty()) b.id = b.dir.parent_path().filename().string();
  b.name = get_string(t, file, "name", true);
  b.roof_type = get_string(t, file, "roof_type", true);
  bool roof_ok = false;
  for (const auto& r : roof_type_table()) roof_ok = roof_ok || b.roof_type == r.code;
  if (!roof_ok)
    throw DataError(file, fmt::format("key 'roof_type': '{}' is not a roof type (DH DG DP SH SA SP SO SG SF)", b.roof_type));
  const toml::node* g = t.get("grade");
  if (!g) throw DataError(file, "missing key 'grade'");
  const auto gv = g->value<std::int64_t>();
  if (!g->is_integer() || !gv) throw DataError(file, "key 'grade' must be an integer");
  if (*gv < 0 || *gv > 10) throw DataError(file, fmt::format("key 'grade': {} is outside 0..10", *gv));
  b.grade = int(*gv);
  b.cloud = existing_file(b.dir, get_string(t, file, "cloud", true), file, "cloud");
  if (auto s = get_string(t, file, "detections", false); !s.empty())
    b.detections = existing_file(b.dir, s, file, "detections");
  if (auto s = get_string(t, file, "truth", false); !s.empty()) b.truth = existing_file(b.dir, s, file, "truth");
  if (auto s = get_string(t, file, "images", false); !s.empty())
    b.images = existing_file(b.dir, s, file, "images", true);
  if (auto s = get_string(t, file, "cameras", false); !s.empty()) {
    const fs::path p = fs::path(s).is_absolute() ? fs::path(s) : b.dir / s;
    b.cameras = existing_file(b.dir, s, file, "cameras", fs::is_directory(p, ec));  // a model folder or a file
  }
  if (auto s = get_string(t, file, "image_boxes", false); !s.empty())
    b.image_boxes = existing_file(b.dir, s, file, "image_boxes");
  if (auto s = get_string(t, file, "model", false); !s.empty()) b.model = existing_file(b.dir, s, file, "model");
  if ((b.image_boxes || b.model) && !(b.images && b.cameras))
    throw DataError(file, fmt::format("key '{}' needs the photos: give 'images' (folder) and 'cameras' (poses) too",
                                      b.image_boxes ? "image_boxes" : "model"));
  return b;
}

std::vector<Detection> read_detections(const fs::path& file) {
  const std::string text = read_file(file);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw DataError(file, std::string("not valid JSON: ") + e.what());
  }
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
                                                "box", "sphere", "image_box"};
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
    out.push_back(std::move(det));
    ++i;
  }
  return out;
}

std::vector<TruthComponent> read_truth(const fs::path& file) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file(file));
  } catch (const nlohmann::json::exception& e) {
    throw DataError(file, std::string("not valid JSON: ") + e.what());
  }
  if (!j.is_object() || !j.contains("components") || !j["components"].is_array())
    throw DataError(file, "expected an object with a 'components' array");
  std::vector<TruthComponent> out;
  std::size_t i = 0;
  for (const auto& c : j["components"]) {
    const std::string where = fmt::format("component {}", i++);
    if (!c.is_object() || !c.contains("code") || !c["code"].is_string() || !c.contains("T"))
      throw DataError(file, where + ": needs 'code' and 'T'");
    TruthComponent t;
    t.code = c["code"].get<std::string>();
    if (c.contains("class") && c["class"].is_string()) t.cls = c["class"].get<std::string>();
    const auto& T = c["T"];
    if (!T.is_array() || T.size() != 4) throw DataError(file, where + ": 'T' must be 4 rows of 4 numbers");
    for (int r = 0; r < 4; ++r) {
      const auto& row = T[std::size_t(r)];
      if (!row.is_array() || row.size() != 4) throw DataError(file, where + ": 'T' must be 4 rows of 4 numbers");
      for (int k = 0; k < 4; ++k) {
        if (!row[std::size_t(k)].is_number()) throw DataError(file, where + ": 'T' must be 4 rows of 4 numbers");
        t.T(r, k) = row[std::size_t(k)].get<double>();
        if (!std::isfinite(t.T(r, k))) throw DataError(file, where + ": 'T' not finite");
      }
    }
    out.push_back(t);
  }
  return out;
}

RunInputs resolve_run_inputs(const fs::path& arg) {
  std::error_code ec;
  RunInputs in;
  if (fs::is_directory(arg, ec)) {
    if (!fs::exists(arg / kBuildingFile, ec))
      throw MissingInput(arg / kBuildingFile, "not found (give a building folder or a complex manifest)");
    in.buildings.push_back(fs::absolute(arg).lexically_normal());
    in.name = in.buildings[0].filename().string();
    return in;
  }
  if (!fs::exists(arg, ec)) throw MissingInput(arg, "not found (give a building folder or a complex manifest)");
  const toml::table t = parse_toml(arg);
  for (const auto& [k, v] : t) {
    (void)v;
    if (k.str() != "name" && k.str() != "buildings")
      throw DataError(arg, fmt::format("unknown key '{}' (known: name buildings)", k.str()));
  }
  in.name = get_string(t, arg, "name", true);
  const toml::array* list = t.get_as<toml::array>("buildings");
  if (!list) throw DataError(arg, "missing key 'buildings' (an array of folder paths or globs)");
  const fs::path base = fs::absolute(arg).parent_path();
  std::set<std::string> ids;
  auto add = [&](const fs::path& p, const std::string& entry) {
    const fs::path dir = fs::absolute(p).lexically_normal();
    if (!fs::is_directory(dir, ec)) throw MissingInput(dir, fmt::format("not a folder (buildings entry '{}' in {})", entry, arg.string()));
    if (!fs::exists(dir / kBuildingFile, ec))
      throw MissingInput(dir / kBuildingFile, fmt::format("not found (buildings entry '{}' in {})", entry, arg.string()));
    const std::string id = dir.filename().string();
    if (!ids.insert(id).second) throw DataError(arg, fmt::format("two buildings with the id '{}' (folder names must be unique)", id));
    in.buildings.push_back(dir);
  };
  for (std::size_t i = 0; i < list->size(); ++i) {
    const auto s = (*list)[i].value<std::string>();
    if (!(*list)[i].is_string() || !s || s->empty())
      throw DataError(arg, fmt::format("buildings entry {} must be a non-empty string", i));
    const fs::path p = fs::path(*s).is_absolute() ? fs::path(*s) : base / *s;
    if (s->find_first_of("*?[") == std::string::npos) {
      add(p, *s);
      continue;
    }
    glob_t g{};
    const int rc = ::glob(p.c_str(), GLOB_ONLYDIR, nullptr, &g);
    std::vector<fs::path> found;
    if (rc == 0)
      for (std::size_t k = 0; k < g.gl_pathc; ++k) found.emplace_back(g.gl_pathv[k]);
    ::globfree(&g);
    std::vector<fs::path> dirs;
    for (const auto& f : found)
      if (fs::exists(f / kBuildingFile, ec)) dirs.push_back(f);
    if (dirs.empty()) throw DataError(arg, fmt::format("buildings glob '{}' matches no building folder", *s));
    std::sort(dirs.begin(), dirs.end());
    for (const auto& d : dirs) add(d, *s);
  }
  if (in.buildings.empty()) throw DataError(arg, "'buildings' is empty");
  return in;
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
