// The template library: a folder with catalogue.json and mesh files (binary PLY), plus the
// library-wide rules (ridge row order and count, LoD tolerances, proportion rules, detector classes).
// Template frame: metres, z up, base at z = 0, x along the ridge (the way a beast faces), y across.
#pragma once
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "library/codes.hpp"
#include "library/mesh.hpp"

namespace jishou {

enum class Category { wen_shou, zou_shou, chui_shou, tao_shou, other };
// The immortal and the ten zou shou, in ridge row order; none for every other component.
enum class Beast { none, immortal, dragon, phoenix, lion, tian_ma, hai_ma, suan_ni, xia_yu, xie_zhi, dou_niu, xing_shi };

std::string_view to_string(Category c);                        // "wen_shou", ...
std::optional<Category> category_from_string(std::string_view s);
std::string_view to_string(Beast b);                           // "tian_ma", ...; "none"
std::optional<Beast> beast_from_string(std::string_view s);
// The category a code's component stands for (R-DE-WS wen shou ... everything else other).
Category category_for_code(const ComponentCode& code);

struct BeastInfo {
  Beast beast;
  const char* english;
  const char* pinyin;
  const char* hanzi;
};
// Immortal, dragon, phoenix, lion, tian ma, hai ma, suan ni, xia yu, xie zhi, dou niu, xing shi.
std::span<const BeastInfo> ridge_row_order();
const BeastInfo& beast_info(Beast b);  // b != none

// A rule check: ok, or the reasons it failed (never a silent false).
struct RuleCheck {
  bool ok = true;
  std::vector<std::string> reasons;
};
// Count rule: the zou shou behind the immortal are odd in number and at most 9; 10 only on a DH roof.
RuleCheck check_ridge_count(std::string_view roof_type, int beasts_after_immortal);
// A whole row (outer end first): immortal, then the first n beasts of the row order, count rule.
RuleCheck check_ridge_row(std::string_view roof_type, std::span<const Beast> row);

// The 14 classes of the ridge-beast detector (shared/data/ridge-beast-annotations/classes.txt),
// in the file's index order (which swaps hai ma/tian ma and xia yu/suan ni against the row order).
struct DetectorClass {
  int index;
  const char* label;  // pinyin as in classes.txt ("hangshi" is the xing shi)
  const char* hanzi;
  Category category;
  Beast beast;
};
std::span<const DetectorClass> detector_classes();
// Components outside the detector's classes that the roof's slot rules place, by pinyin name (the
// entries' names.pinyin): tile ends "goutou" and "dishui", the finial "baoding". Detections may
// name them as their class; the run expands such a class to the library's entries of that name.
std::span<const char* const> slot_component_names();

// LoD → registration acceptance tolerance (m). The seed lists LoD 300 at 0.01 m; the project
// brief fixes LoD 300 at 0.02 m (its acceptance tolerance), which this table follows.
struct LodTolerance {
  int lod;
  double tolerance_m;
};
std::span<const LodTolerance> lod_tolerance_table();  // 100 0.05, 200 0.02, 300 0.02, 400 0.01, 500 0.005
double lod_tolerance_m(int lod);                      // throws DataError for a LoD not in the table

// Proportion rules (seed's Table 3) on the axis-aligned box of a template in the template frame:
// width = length = extent along x, thickness = extent along y, height = extent along z.
enum class Extent { x, y, z };
struct ProportionTerm {
  Extent numerator;
  Extent denominator;
  double min_ratio;  // numerator / denominator in [min_ratio, max_ratio] (before tolerance)
  double max_ratio;
};
struct ProportionRule {
  const char* id;  // "wen_shou", ...; "none" has no terms
  Category category;
  const char* description;
  int term_count;
  ProportionTerm terms[2];
};
// Relative tolerance on every ratio bound: min*(1-t) <= ratio <= max*(1+t).
inline constexpr double kProportionTolerance = 0.05;
std::span<const ProportionRule> proportion_rules();
const ProportionRule& proportion_rule_for(Category c);
const ProportionRule* find_proportion_rule(std::string_view id);
// Checks a mesh (template frame, metres) against a rule; reasons name the ratio and its bounds.
RuleCheck check_proportions(const ProportionRule& rule, const Mesh& mesh);

struct Names {
  std::string english;
  std::string pinyin;
  std::string hanzi;
};

// One template of the catalogue.
struct Entry {
  std::string code;              // valid component code, unique in the library
  Names names;
  Category category = Category::other;  // must match category_for_code(code)
  Beast beast = Beast::none;     // required for zou shou, none otherwise
  int lod = 300;                 // one of lod_tolerance_table()
  double nominal_size_m = 0.0;   // largest extent of the mesh (m, after unit conversion)
  std::string units = "m";       // units of the mesh file: m, cm or mm
  std::string up_axis = "+z";    // up axis of the mesh file: +z or +y (load_mesh turns it to +z)
  std::string proportion_rule;   // id of proportion_rule_for(category)
  std::string location;          // where on the roof it sits
  std::string function;          // what it does (structural / protective role)
  std::string cultural_note;
  std::string mesh;              // path relative to the library folder, inside it
  std::string sha256;            // 64 lower-case hex digits of the mesh file
};

struct Library {
  std::filesystem::path dir;     // the library folder
  std::string name;
  std::string description;
  std::vector<Entry> entries;

  const Entry* find(std::string_view code) const;  // nullptr when absent
};

inline constexpr const char* kCatalogueFile = "catalogue.json";

// Loads DIR/catalogue.json, checking its schema: DataError names catalogue.json, the entry and the
// field; MissingInput when DIR or the file is absent. Does not read the meshes.
Library load_library(const std::filesystem::path& dir);
// The same checks on catalogue JSON in memory (fuzzing, embedded data): DataError names `name`,
// the entry and the field; the result's dir is `dir`.
Library parse_catalogue_json(const std::string& text, const std::string& name, const std::filesystem::path& dir = {});
// Writes lib.dir/catalogue.json atomically (after checking every entry as load_library would).
void save_library(const Library& lib);
// JSON of one entry / the whole catalogue (the catalogue.json schema).
nlohmann::ordered_json entry_to_json(const Entry& e);
nlohmann::ordered_json library_to_json(const Library& lib);

// The mesh file of an entry, resolved inside the library; DataError when the path leaves it.
std::filesystem::path mesh_path(const Library& lib, const Entry& e);
// Reads an entry's mesh (any format read_mesh reads), checks its hash and content (no faces with
// bad indices or non-finite corners), converts to metres and z up.
Mesh load_mesh(const Library& lib, const Entry& e);
// The template's nominal scale: the entry's nominal size over the mesh's largest extent (1 when
// the mesh is empty). Registration starts from it; the run's size checks compare against it.
double nominal_scale(const Entry& e, const Mesh& m);

// Everything wrong with a library folder, one issue per problem found.
enum class IssueKind { catalogue, bad_code, duplicate_code, bad_field, path_escape, missing_mesh, broken_mesh,
                       hash_mismatch, proportion, nominal_size };
std::string_view to_string(IssueKind k);
struct ValidationIssue {
  IssueKind kind;
  std::string code;     // the entry's code ("" for catalogue-wide problems)
  std::string message;  // "catalogue.json: entry 4 (DHRDEWS01): ..."
};
struct ValidationReport {
  std::filesystem::path dir;
  std::size_t entries_checked = 0;
  std::vector<ValidationIssue> issues;
  bool ok() const { return issues.empty(); }
  bool has(IssueKind k) const;
};
// Checks the catalogue and every mesh: codes, duplicates, paths, hashes, mesh content,
// proportion rules, nominal sizes. Never throws for bad content (only reports it).
ValidationReport validate_library(const std::filesystem::path& dir);
// The part of that check a run makes when it opens a library: every entry's mesh inside the
// folder, present, and of the catalogue's SHA-256 (the content was checked when it was imported).
std::vector<ValidationIssue> check_library_files(const Library& lib);

// Adds a mesh file to a library: checks the code (valid, new), reads the mesh, checks the
// proportion rule, copies it as binary PLY to meshes/CODE.ply, hashes it, saves the catalogue.
struct ImportSpec {
  std::string code;
  Names names;                          // empty english: the component's table name
  std::optional<int> lod;               // default 300
  std::optional<double> nominal_size_m; // default: the mesh's largest extent; must agree within 10 %
  std::optional<Beast> beast;           // required for zou shou codes
  std::string units = "m";
  std::string up_axis = "+z";
  std::string location, function, cultural_note;
};
// Relative tolerance between nominal_size_m and the mesh's largest extent.
inline constexpr double kNominalSizeTolerance = 0.10;
Entry import_template(const std::filesystem::path& library_dir, const std::filesystem::path& mesh_file,
                      const ImportSpec& spec);

}  // namespace jishou
