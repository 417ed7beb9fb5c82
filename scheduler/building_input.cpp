#include "scheduler/building_input.hpp"

#include <algorithm>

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

}  // namespace

bool is_epsg_code(std::string_view text) {
  constexpr std::string_view prefix = "EPSG:";
  if (text.size() <= prefix.size() || text.substr(0, prefix.size()) != prefix) return false;
  const std::string_view digits = text.substr(prefix.size());
  if (digits.size() > kEpsgMaxDigits || digits[0] == '0') return false;
  return std::all_of(digits.begin(), digits.end(), [](char ch) { return ch >= '0' && ch <= '9'; });
}

BuildingInput load_building(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw MissingInput(dir, "not a building folder");
  const fs::path file = dir / kBuildingFile;
  if (!fs::exists(file, ec)) throw MissingInput(file, "not found (a building folder holds building.toml)");
  const toml::table t = parse_toml(file);
  static const std::set<std::string> known = {"name", "roof_type", "grade", "cloud", "detections",
                                              "truth", "images", "cameras", "image_boxes", "model", "crs"};
  for (const auto& [k, v] : t) {
    (void)v;
    if (!known.count(std::string(k.str())))
      throw DataError(file, fmt::format("unknown key '{}' (known: name roof_type grade cloud detections truth images "
                                        "cameras image_boxes model crs)", k.str()));
  }
  BuildingInput b;
  b.dir = fs::absolute(dir).lexically_normal();
  b.id = b.dir.filename().string();
  if (b.id.empty()) b.id = b.dir.parent_path().filename().string();
  b.name = get_string(t, file, "name", true);
  b.roof_type = get_string(t, file, "roof_type", false);  // absent: the roof fit chooses it
  bool roof_ok = b.roof_type.empty();
  for (const auto& r : roof_type_table()) roof_ok = roof_ok || b.roof_type == r.code;
  if (!roof_ok)
    throw DataError(file, fmt::format("key 'roof_type': '{}' is not a roof type (DH DG DP SH SA SP SO SG SF)", b.roof_type));
  b.grade = -1;  // absent: the zou shou rows the roof stage finds say it
  if (const toml::node* g = t.get("grade")) {
    const auto gv = g->value<std::int64_t>();
    if (!g->is_integer() || !gv) throw DataError(file, "key 'grade' must be an integer");
    if (*gv < 0 || *gv > 10) throw DataError(file, fmt::format("key 'grade': {} is outside 0..10", *gv));
    b.grade = int(*gv);
  }
  b.crs = get_string(t, file, "crs", false);
  if (!b.crs.empty() && !is_epsg_code(b.crs))
    throw DataError(file, fmt::format("key 'crs': '{}' is not an EPSG code (write it as EPSG:<number>, e.g. EPSG:4547)",
                                      b.crs));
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

}  // namespace jishou
