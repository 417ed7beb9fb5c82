// catalogue.json: schema checks, load/save, mesh loading with hash checks, library validation, import.
#include "library/catalogue.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "library/mesh_io.hpp"
#include "library/sha256.hpp"

namespace jishou {
namespace fs = std::filesystem;
using json = nlohmann::json;
using ojson = nlohmann::ordered_json;

namespace {

constexpr const char* kFormat = "jishou-library";
constexpr int kSchemaVersion = 1;

// A problem found while reading one entry: its kind and the text after "entry N (CODE): ".
struct EntryProblem {
  IssueKind kind;
  std::string text;
};

const std::set<std::string>& entry_keys() {
  static const std::set<std::string> keys = {"code", "names", "category", "beast", "lod", "nominal_size_m",
                                             "units", "up_axis", "proportion_rule", "location", "function",
                                             "cultural_note", "mesh", "sha256"};
  return keys;
}

std::string get_string(const json& obj, const char* key, bool required, std::string fallback = {}) {
  auto it = obj.find(key);
  if (it == obj.end()) {
    if (required) throw EntryProblem{IssueKind::bad_field, fmt::format("field '{}' is missing", key)};
    return fallback;
  }
  if (!it->is_string()) throw EntryProblem{IssueKind::bad_field, fmt::format("field '{}' must be a string", key)};
  return it->get<std::string>();
}

bool is_hex64(const std::string& s) {
  if (s.size() != 64) return false;
  for (char c : s)
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  return true;
}

double unit_scale(const std::string& units) {
  if (units == "m") return 1.0;
  if (units == "cm") return 0.01;
  if (units == "mm") return 0.001;
  return 0.0;
}

// Rejects a mesh path that is empty, absolute or has a ".." component (lexical check).
std::optional<std::string> lexical_path_problem(const std::string& rel) {
  if (rel.empty()) return "mesh path is empty";
  const fs::path p(rel);
  if (p.is_absolute() || p.has_root_name() || p.has_root_directory())
    return fmt::format("mesh path '{}' is absolute: it must be relative to the library folder", rel);
  for (const auto& part : p)
    if (part == "..") return fmt::format("mesh path '{}' leaves the library folder ('..')", rel);
  return std::nullopt;
}

// Checks everything of an entry that does not need the mesh file; throws EntryProblem.
void check_entry(const Entry& e) {
  ComponentCode code;
  try {
    code = parse_code(e.code);
  } catch (const CodeError& err) {
    throw EntryProblem{IssueKind::bad_code, err.what()};
  }
  if (e.names.english.empty()) throw EntryProblem{IssueKind::bad_field, "names.english is empty"};
  const Category expected = category_for_code(code);
  if (e.category != expected)
    throw EntryProblem{IssueKind::bad_field, fmt::format("category '{}' does not match the code's component {} ({})",
                                                         to_string(e.category), code.component, to_string(expected))};
  if (e.category == Category::zou_shou && e.beast == Beast::none)
    throw EntryProblem{IssueKind::bad_field, "a zou shou needs 'beast' (immortal, dragon, ... xing_shi)"};
  if (e.category != Category::zou_shou && e.beast != Beast::none)
    throw EntryProblem{IssueKind::bad_field,
                       fmt::format("'beast' {} is only for zou shou, this is {}", to_string(e.beast), to_string(e.category))};
  bool lod_ok = false;
  for (const auto& l : lod_tolerance_table()) lod_ok |= l.lod == e.lod;
  if (!lod_ok) throw EntryProblem{IssueKind::bad_field, fmt::format("lod {} is not one of 100 200 300 400 500", e.lod)};
  if (!(std::isfinite(e.nominal_size_m) && e.nominal_size_m > 0 && e.nominal_size_m < 100))
    throw EntryProblem{IssueKind::bad_field,
                       fmt::format("nominal_size_m {} must be a size in metres in (0, 100)", e.nominal_size_m)};
  if (unit_scale(e.units) == 0.0)
    throw EntryProblem{IssueKind::bad_field, fmt::format("units '{}' is not one of m cm mm", e.units)};
  if (e.up_axis != "+z" && e.up_axis != "+y")
    throw EntryProblem{IssueKind::bad_field, fmt::format("up_axis '{}' is not one of +z +y", e.up_axis)};
  const ProportionRule& rule = proportion_rule_for(e.category);
  if (e.proportion_rule != rule.id)
    throw EntryProblem{IssueKind::bad_field, fmt::format("proportion_rule '{}' must be '{}' for category {}",
                                                         e.proportion_rule, rule.id, to_string(e.category))};
  if (auto problem = lexical_path_problem(e.mesh)) throw EntryProblem{IssueKind::path_escape, *problem};
  if (!is_hex64(e.sha256))
    throw EntryProblem{IssueKind::bad_field, "sha256 must be 64 lower-case hex digits"};
}

Entry entry_from_json(const json& j) {
  if (!j.is_object()) throw EntryProblem{IssueKind::bad_field, "must be a JSON object"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!entry_keys().count(it.key()))
      throw EntryProblem{IssueKind::bad_field, fmt::format("unknown field '{}'", it.key())};
  Entry e;
  e.code = get_string(j, "code", true);
  auto names = j.find("names");
  if (names == j.end() || !names->is_object())
    throw EntryProblem{IssueKind::bad_field, "field 'names' must be an object {english, pinyin, hanzi}"};
  for (auto it = names->begin(); it != names->end(); ++it)
    if (it.key() != "english" && it.key() != "pinyin" && it.key() != "hanzi")
      throw EntryProblem{IssueKind::bad_field, fmt::format("unknown field 'names.{}'", it.key())};
  e.names.english = get_string(*names, "english", true);
  e.names.pinyin = get_string(*names, "pinyin", false);
  e.names.hanzi = get_string(*names, "hanzi", false);
  const std::string cat = get_string(j, "category", true);
  auto c = category_from_string(cat);
  if (!c)
    throw EntryProblem{IssueKind::bad_field,
                       fmt::format("category '{}' is not one of wen_shou zou_shou chui_shou tao_shou other", cat)};
  e.category = *c;
  if (auto it = j.find("beast"); it != j.end() && !it->is_null()) {
    if (!it->is_string()) throw EntryProblem{IssueKind::bad_field, "field 'beast' must be a string"};
    auto b = beast_from_string(it->get<std::string>());
    if (!b)
      throw EntryProblem{IssueKind::bad_field, fmt::format("beast '{}' is not one of immortal dragon phoenix lion "
                                                           "tian_ma hai_ma suan_ni xia_yu xie_zhi dou_niu xing_shi",
                                                           it->get<std::string>())};
    e.beast = *b;
  }
  auto lod = j.find("lod");
  if (lod == j.end() || !lod->is_number_integer())
    throw EntryProblem{IssueKind::bad_field, "field 'lod' must be an integer (100 200 300 400 500)"};
  const auto lod_value = lod->get<long long>();
  e.lod = (lod_value > 0 && lod_value < 100000) ? int(lod_value) : -1;
  auto size = j.find("nominal_size_m");
  if (size == j.end() || !size->is_number())
    throw EntryProblem{IssueKind::bad_field, "field 'nominal_size_m' must be a number (metres)"};
  e.nominal_size_m = size->get<double>();
  e.units = get_string(j, "units", false, "m");
  e.up_axis = get_string(j, "up_axis", false, "+z");
  e.proportion_rule = get_string(j, "proportion_rule", false, proportion_rule_for(e.category).id);
  e.location = get_string(j, "location", false);
  e.function = get_string(j, "function", false);
  e.cultural_note = get_string(j, "cultural_note", false);
  e.mesh = get_string(j, "mesh", true);
  e.sha256 = get_string(j, "sha256", true);
  check_entry(e);
  return e;
}

std::string entry_label(std::size_t index, const std::string& code) {
  return code.empty() ? fmt::format("entry {}", index + 1) : fmt::format("entry {} ({})", index + 1, code);
}

// Parses catalogue JSON `text` (messages name `name`) into a library in `dir`. With `issues`,
// problems are collected and bad entries skipped; without, the first problem is thrown as DataError.
Library parse_catalogue_text(const std::string& text, const std::string& name, const fs::path& dir,
                             std::vector<ValidationIssue>* issues) {
  auto report = [&](IssueKind kind, const std::string& code, const std::string& problem) {
    if (!issues) throw DataError(name, problem);
    issues->push_back({kind, code, name + ": " + problem});
  };
  Library lib;
  lib.dir = dir;
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {
    report(IssueKind::catalogue, "", fmt::format("not valid JSON: {}", e.what()));
    return lib;
  }
  if (!root.is_object()) {
    report(IssueKind::catalogue, "", "the top level must be a JSON object");
    return lib;
  }
  for (auto it = root.begin(); it != root.end(); ++it) {
    const std::string& k = it.key();
    if (k != "format" && k != "schema_version" && k != "name" && k != "description" && k != "entries")
      report(IssueKind::catalogue, "", fmt::format("unknown top-level field '{}'", k));
  }
  if (root.value("format", json()) != json(kFormat)) {
    report(IssueKind::catalogue, "", fmt::format("field 'format' must be \"{}\"", kFormat));
    return lib;
  }
  auto version = root.find("schema_version");
  if (version == root.end() || !version->is_number_integer() || version->get<long long>() != kSchemaVersion) {
    report(IssueKind::catalogue, "", fmt::format("field 'schema_version' must be {}", kSchemaVersion));
    return lib;
  }
  if (auto n = root.find("name"); n != root.end()) {
    if (n->is_string()) lib.name = n->get<std::string>();
    else report(IssueKind::catalogue, "", "field 'name' must be a string");
  }
  if (auto d = root.find("description"); d != root.end()) {
    if (d->is_string()) lib.description = d->get<std::string>();
    else report(IssueKind::catalogue, "", "field 'description' must be a string");
  }
  auto entries = root.find("entries");
  if (entries == root.end() || !entries->is_array()) {
    report(IssueKind::catalogue, "", "field 'entries' must be an array");
    return lib;
  }
  std::set<std::string> seen;
  for (std::size_t i = 0; i < entries->size(); ++i) {
    const json& j = (*entries)[i];
    std::string code;
    if (j.is_object() && j.contains("code") && j["code"].is_string()) code = j["code"].get<std::string>();
    try {
      Entry e = entry_from_json(j);
      if (!seen.insert(e.code).second) {
        report(IssueKind::duplicate_code, e.code,
               fmt::format("{}: duplicate code {} (each code names one template)", entry_label(i, code), e.code));
        continue;
      }
      lib.entries.push_back(std::move(e));
    } catch (const EntryProblem& p) {
      report(p.kind, code, fmt::format("{}: {}", entry_label(i, code), p.text));
    } catch (const json::exception& ex) {
      report(IssueKind::bad_field, code, fmt::format("{}: {}", entry_label(i, code), ex.what()));
    }
  }
  return lib;
}

// Parses DIR/catalogue.json (see parse_catalogue_text); MissingInput when DIR or the file is absent.
Library parse_catalogue(const fs::path& dir, std::vector<ValidationIssue>* issues) {
  const fs::path file = dir / kCatalogueFile;
  if (!fs::is_directory(dir)) throw MissingInput(dir, "library folder does not exist");
  if (!fs::exists(file)) throw MissingInput(file, "no catalogue.json in the library folder");
  return parse_catalogue_text(read_file(file), file.string(), dir, issues);
}

bool path_inside(const fs::path& inner, const fs::path& outer) {
  auto i = inner.begin();
  for (auto o = outer.begin(); o != outer.end(); ++o, ++i) {
    if (o->empty()) continue;  // trailing separator
    if (i == inner.end() || *i != *o) return false;
  }
  return true;
}

// Template meshes are read by read_mesh (any format it reads) but more strictly: a template with
// faces that have out-of-range indices or non-finite corners is broken, not cleaned (degenerate
// triangles are still dropped). Throws DataError naming the file.
void refuse_cleaned_mesh(const MeshFileInfo& info, const fs::path& path) {
  if (info.dropped_bad_index > 0)
    throw DataError(path, fmt::format("{} faces have fewer than 3 corners or out-of-range vertex indices",
                                      info.dropped_bad_index));
  if (info.dropped_nonfinite > 0)
    throw DataError(path, fmt::format("{} triangles have a non-finite (NaN or infinite) corner", info.dropped_nonfinite));
}

// A library mesh from its bytes (already read for the hash), format by the file's extension.
Mesh template_mesh_from_bytes(const std::string& bytes, const fs::path& path) {
  std::string format = path.extension().string();
  if (!format.empty()) format.erase(0, 1);
  MeshFileInfo info;
  Mesh m = read_mesh_bytes(bytes, path.string(), format, &info);
  refuse_cleaned_mesh(info, path);
  return m;
}

// A mesh file to import (glTF may reference buffer files beside it).
Mesh read_template_mesh(const fs::path& path) {
  MeshFileInfo info;
  Mesh m = read_mesh(path, &info);
  refuse_cleaned_mesh(info, path);
  return m;
}

// Converts a mesh read in `units` with `up_axis` to metres, z up.
void to_template_frame(Mesh& m, const std::string& units, const std::string& up_axis) {
  const double s = unit_scale(units);
  const bool y_up = up_axis == "+y";
  auto conv = [&](const Eigen::Vector3d& p) {
    Eigen::Vector3d q = p * s;
    return y_up ? Eigen::Vector3d(q.x(), -q.z(), q.y()) : q;
  };
  const Eigen::Vector3d origin = conv(m.origin);
  for (auto& v : m.vertices) v = conv(v.cast<double>()).cast<float>();
  m.origin = origin;
}

double largest_extent(const Mesh& m) {
  const auto [lo, hi] = m.local_bounds();
  return double((hi - lo).maxCoeff());
}

}  // namespace

const Entry* Library::find(std::string_view code) const {
  for (const auto& e : entries)
    if (e.code == code) return &e;
  return nullptr;
}

std::string_view to_string(IssueKind k) {
  switch (k) {
    case IssueKind::catalogue: return "catalogue";
    case IssueKind::bad_code: return "bad_code";
    case IssueKind::duplicate_code: return "duplicate_code";
    case IssueKind::bad_field: return "bad_field";
    case IssueKind::path_escape: return "path_escape";
    case IssueKind::missing_mesh: return "missing_mesh";
    case IssueKind::broken_mesh: return "broken_mesh";
    case IssueKind::hash_mismatch: return "hash_mismatch";
    case IssueKind::proportion: return "proportion";
    case IssueKind::nominal_size: return "nominal_size";
  }
  return "catalogue";
}

bool ValidationReport::has(IssueKind k) const {
  for (const auto& i : issues)
    if (i.kind == k) return true;
  return false;
}

Library load_library(const fs::path& dir) { return parse_catalogue(dir, nullptr); }

Library parse_catalogue_json(const std::string& text, const std::string& name, const fs::path& dir) {
  return parse_catalogue_text(text, name, dir, nullptr);
}

ojson entry_to_json(const Entry& e) {
  ojson j;
  j["code"] = e.code;
  j["names"] = {{"english", e.names.english}, {"pinyin", e.names.pinyin}, {"hanzi", e.names.hanzi}};
  j["category"] = to_string(e.category);
  if (e.beast != Beast::none) j["beast"] = to_string(e.beast);
  j["lod"] = e.lod;
  j["nominal_size_m"] = e.nominal_size_m;
  j["units"] = e.units;
  j["up_axis"] = e.up_axis;
  j["proportion_rule"] = e.proportion_rule;
  j["location"] = e.location;
  j["function"] = e.function;
  j["cultural_note"] = e.cultural_note;
  j["mesh"] = e.mesh;
  j["sha256"] = e.sha256;
  return j;
}

ojson library_to_json(const Library& lib) {
  ojson j;
  j["format"] = kFormat;
  j["schema_version"] = kSchemaVersion;
  j["name"] = lib.name;
  j["description"] = lib.description;
  ojson arr = ojson::array();
  for (const auto& e : lib.entries) arr.push_back(entry_to_json(e));
  j["entries"] = std::move(arr);
  return j;
}

void save_library(const Library& lib) {
  const fs::path file = lib.dir / kCatalogueFile;
  std::set<std::string> seen;
  for (std::size_t i = 0; i < lib.entries.size(); ++i) {
    const Entry& e = lib.entries[i];
    try {
      check_entry(e);
    } catch (const EntryProblem& p) {
      throw DataError(file, fmt::format("{}: {}", entry_label(i, e.code), p.text));
    }
    if (!seen.insert(e.code).second)
      throw DataError(file, fmt::format("{}: duplicate code {}", entry_label(i, e.code), e.code));
  }
  write_text_atomic(file, library_to_json(lib).dump(2) + "\n");
}

fs::path mesh_path(const Library& lib, const Entry& e) {
  const fs::path file = lib.dir / kCatalogueFile;
  if (auto problem = lexical_path_problem(e.mesh)) throw DataError(file, fmt::format("{}: {}", e.code, *problem));
  const fs::path p = lib.dir / e.mesh;
  std::error_code ec;
  const fs::path root = fs::weakly_canonical(lib.dir, ec);
  const fs::path real = fs::weakly_canonical(p, ec);
  if (ec || !path_inside(real, root))
    throw DataError(file, fmt::format("{}: mesh path '{}' leaves the library folder (through a symbolic link)",
                                      e.code, e.mesh));
  return p;
}

Mesh load_mesh(const Library& lib, const Entry& e) {
  const fs::path p = mesh_path(lib, e);
  if (!fs::is_regular_file(p)) throw MissingInput(p, fmt::format("mesh file of {} is missing", e.code));
  const std::string bytes = read_file(p);
  const std::string digest = sha256_hex(bytes);
  if (digest != e.sha256)
    throw DataError(p, fmt::format("SHA-256 {} does not match the catalogue's {} for {} (file changed or corrupt)",
                                   digest, e.sha256, e.code));
  Mesh m = template_mesh_from_bytes(bytes, p);
  to_template_frame(m, e.units, e.up_axis);
  return m;
}

namespace {

// An entry's mesh file as bytes when it is inside the library, there and of the catalogue's hash;
// otherwise the issue is added and nullopt returned.
std::optional<std::string> checked_mesh_bytes(const Library& lib, const Entry& e, std::vector<ValidationIssue>& issues) {
  auto add = [&](IssueKind k, const std::string& msg) { issues.push_back({k, e.code, msg}); };
  fs::path p;
  try {
    p = mesh_path(lib, e);
  } catch (const Error& err) {
    add(IssueKind::path_escape, err.what());
    return std::nullopt;
  }
  if (!fs::is_regular_file(p)) {
    add(IssueKind::missing_mesh, fmt::format("{}: mesh file of {} is missing", p.string(), e.code));
    return std::nullopt;
  }
  std::string bytes;
  try {
    bytes = read_file(p);
  } catch (const Error& err) {
    add(IssueKind::missing_mesh, err.what());
    return std::nullopt;
  }
  const std::string digest = sha256_hex(bytes);
  if (digest != e.sha256) {
    add(IssueKind::hash_mismatch,
        fmt::format("{}: SHA-256 {} does not match the catalogue's {} for {}", p.string(), digest, e.sha256, e.code));
    return std::nullopt;
  }
  return bytes;
}

}  // namespace

std::vector<ValidationIssue> check_library_files(const Library& lib) {
  std::vector<ValidationIssue> issues;
  for (const Entry& e : lib.entries) checked_mesh_bytes(lib, e, issues);
  return issues;
}

ValidationReport validate_library(const fs::path& dir) {
  ValidationReport rep;
  rep.dir = dir;
  Library lib;
  try {
    lib = parse_catalogue(dir, &rep.issues);
  } catch (const Error& e) {
    rep.issues.push_back({IssueKind::catalogue, "", e.what()});
    return rep;
  }
  for (const Entry& e : lib.entries) {
    ++rep.entries_checked;
    auto add = [&](IssueKind k, const std::string& msg) { rep.issues.push_back({k, e.code, msg}); };
    const std::optional<std::string> bytes = checked_mesh_bytes(lib, e, rep.issues);
    if (!bytes) continue;
    const fs::path p = mesh_path(lib, e);
    Mesh m;
    try {
      m = template_mesh_from_bytes(*bytes, p);
    } catch (const Error& err) {
      add(IssueKind::broken_mesh, err.what());
      continue;
    }
    to_template_frame(m, e.units, e.up_axis);
    RuleCheck rule = check_proportions(proportion_rule_for(e.category), m);
    for (const auto& why : rule.reasons) add(IssueKind::proportion, fmt::format("{}: {}: {}", p.string(), e.code, why));
    const double size = largest_extent(m);
    if (std::abs(size - e.nominal_size_m) > kNominalSizeTolerance * e.nominal_size_m)
      add(IssueKind::nominal_size,
          fmt::format("{}: {}: largest extent {:.4f} m disagrees with nominal_size_m {} m by more than {:.0f} %",
                      p.string(), e.code, size, e.nominal_size_m, kNominalSizeTolerance * 100));
  }
  return rep;
}

Entry import_template(const fs::path& library_dir, const fs::path& mesh_file, const ImportSpec& spec) {
  Library lib = load_library(library_dir);
  const ComponentCode code = parse_code(spec.code);
  if (lib.find(spec.code))
    throw DataError(library_dir / kCatalogueFile, fmt::format("code {} is already in the library", spec.code));
  if (!fs::is_regular_file(mesh_file)) throw MissingInput(mesh_file, "mesh file to import does not exist");
  Entry e;
  e.code = spec.code;
  e.category = category_for_code(code);
  const CodeDescription desc = describe_code(code);
  e.names = spec.names;
  if (e.names.english.empty()) {
    e.names.english = desc.component->english;
    if (e.names.pinyin.empty()) e.names.pinyin = desc.component->pinyin;
    if (e.names.hanzi.empty()) e.names.hanzi = desc.component->hanzi;
  }
  e.beast = spec.beast.value_or(Beast::none);
  e.lod = spec.lod.value_or(300);
  e.units = spec.units;
  e.up_axis = spec.up_axis;
  e.proportion_rule = proportion_rule_for(e.category).id;
  e.location = spec.location;
  e.function = spec.function;
  e.cultural_note = spec.cultural_note;
  e.mesh = "meshes/" + spec.code + ".ply";
  if (unit_scale(e.units) == 0.0) throw UsageError(fmt::format("units '{}' is not one of m cm mm", e.units));
  if (e.up_axis != "+z" && e.up_axis != "+y") throw UsageError(fmt::format("up axis '{}' is not one of +z +y", e.up_axis));

  Mesh raw = read_template_mesh(mesh_file);
  Mesh m = raw;
  to_template_frame(m, e.units, e.up_axis);
  const double size = largest_extent(m);
  if (!(size > 0)) throw DataError(mesh_file, "mesh has zero extent");
  e.nominal_size_m = spec.nominal_size_m.value_or(size);
  if (std::abs(size - e.nominal_size_m) > kNominalSizeTolerance * e.nominal_size_m)
    throw DataError(mesh_file, fmt::format("largest extent {:.4f} m disagrees with the nominal size {} m (check "
                                           "--units / --nominal-size)", size, e.nominal_size_m));
  RuleCheck rule = check_proportions(proportion_rule_for(e.category), m);
  if (!rule.ok) throw DataError(mesh_file, rule.reasons.front());
  e.sha256 = std::string(64, '0');  // stand-in until the file is written: check the rest first
  try {
    check_entry(e);
  } catch (const EntryProblem& p) {
    throw DataError(mesh_file, fmt::format("cannot import as {}: {}", e.code, p.text));
  }
  const fs::path dest = library_dir / e.mesh;
  MeshWriteSettings ws;
  ws.comment = "jishou template " + e.code + " imported from " + mesh_file.filename().string();
  write_mesh(dest, raw, ws);
  e.sha256 = sha256_file_hex(dest);
  lib.entries.push_back(e);
  save_library(lib);
  return e;
}

double nominal_scale(const Entry& e, const Mesh& m) {
  const auto [lo, hi] = m.local_bounds();
  const double ext = double((hi - lo).maxCoeff());
  return ext > 0 ? e.nominal_size_m / ext : 1.0;
}

}  // namespace jishou
