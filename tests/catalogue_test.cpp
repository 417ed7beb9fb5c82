// The catalogue: library-wide rules (ridge row, count rule, detector classes, LoD, proportions),
// catalogue.json round trip and schema errors, mesh loading, and every refusal of validate_library.
#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "library/atomic_file.hpp"
#include "library/catalogue.hpp"
#include "library/error.hpp"
#include "library/ply.hpp"
#include "library/sha256.hpp"
#include "tests/fixtures.hpp"
#include "tests/test_support.hpp"

using namespace jishou;
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

Mesh box(double x, double y, double z) { return test::template_box(x, y, z); }

void write_box(const fs::path& p, const Mesh& m, double scale = 1.0) {
  std::vector<Eigen::Vector3d> pos;
  for (const auto& v : m.vertices) pos.push_back(v.cast<double>() * scale);
  write_ply(p, pos, {}, m.faces);
}

// Three templates that keep their rules: SARDEZS01, SHRDETS01, SHRTIGT01 (see tests/fixtures.hpp).
Library small_library(const fs::path& dir) { return test::write_small_library(dir); }

json read_catalogue(const fs::path& dir) { return json::parse(read_file(dir / kCatalogueFile)); }
void write_catalogue(const fs::path& dir, const json& j) { write_text_atomic(dir / kCatalogueFile, j.dump(2)); }

// validate_library must refuse with an issue of `kind` whose message holds every fragment.
void expect_issue(const fs::path& dir, IssueKind kind, std::initializer_list<std::string> fragments) {
  const ValidationReport rep = validate_library(dir);
  EXPECT_FALSE(rep.ok());
  bool found = false;
  for (const auto& i : rep.issues) {
    if (i.kind != kind) continue;
    found = true;
    for (const auto& f : fragments) EXPECT_NE(i.message.find(f), std::string::npos) << "'" << f << "' not in: " << i.message;
  }
  EXPECT_TRUE(found) << "no issue of kind " << to_string(kind);
}

void expect_load_error(const fs::path& dir, std::initializer_list<std::string> fragments) {
  try {
    load_library(dir);
    FAIL() << "load_library accepted a bad catalogue";
  } catch (const DataError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("catalogue.json"), std::string::npos) << msg;
    for (const auto& f : fragments) EXPECT_NE(msg.find(f), std::string::npos) << "'" << f << "' not in: " << msg;
  }
}

}  // namespace

TEST(LibraryRules, RidgeRowOrder) {
  const auto row = ridge_row_order();
  ASSERT_EQ(row.size(), 11u);
  const Beast want[] = {Beast::immortal, Beast::dragon, Beast::phoenix, Beast::lion, Beast::tian_ma, Beast::hai_ma,
                        Beast::suan_ni, Beast::xia_yu, Beast::xie_zhi, Beast::dou_niu, Beast::xing_shi};
  for (std::size_t i = 0; i < row.size(); ++i) {
    EXPECT_EQ(row[i].beast, want[i]);
    EXPECT_EQ(beast_from_string(to_string(want[i])), want[i]);
  }
  EXPECT_STREQ(beast_info(Beast::xing_shi).hanzi, "行什");
  EXPECT_FALSE(beast_from_string("unicorn"));
}

TEST(LibraryRules, CountRule) {
  for (int n : {1, 3, 5, 7, 9}) EXPECT_TRUE(check_ridge_count("SA", n).ok) << n;
  for (int n : {2, 4, 6, 8}) {
    const RuleCheck r = check_ridge_count("DH", n);
    EXPECT_FALSE(r.ok);
    ASSERT_FALSE(r.reasons.empty());
    EXPECT_NE(r.reasons[0].find("odd"), std::string::npos) << r.reasons[0];
  }
  EXPECT_TRUE(check_ridge_count("DH", 10).ok);
  const RuleCheck ten = check_ridge_count("DG", 10);
  EXPECT_FALSE(ten.ok);
  EXPECT_NE(ten.reasons.at(0).find("DH"), std::string::npos);
  EXPECT_FALSE(check_ridge_count("DH", 11).ok);
  EXPECT_FALSE(check_ridge_count("DH", 0).ok);
}

TEST(LibraryRules, RidgeRow) {
  std::vector<Beast> taihedian;
  for (const auto& b : ridge_row_order()) taihedian.push_back(b.beast);
  EXPECT_TRUE(check_ridge_row("DH", taihedian).ok);
  const RuleCheck on_sh = check_ridge_row("SH", taihedian);
  EXPECT_FALSE(on_sh.ok);
  const std::vector<Beast> five = {Beast::immortal, Beast::dragon, Beast::phoenix, Beast::lion, Beast::tian_ma,
                                   Beast::hai_ma};
  EXPECT_TRUE(check_ridge_row("SA", five).ok);
  const std::vector<Beast> swapped = {Beast::immortal, Beast::phoenix, Beast::dragon, Beast::lion};
  const RuleCheck s = check_ridge_row("SA", swapped);
  EXPECT_FALSE(s.ok);
  ASSERT_GE(s.reasons.size(), 2u);
  EXPECT_NE(s.reasons[0].find("position 2 holds phoenix, the row order wants dragon"), std::string::npos) << s.reasons[0];
  const std::vector<Beast> no_immortal = {Beast::dragon, Beast::phoenix, Beast::lion};
  const RuleCheck n = check_ridge_row("SA", no_immortal);
  EXPECT_FALSE(n.ok);
  EXPECT_NE(n.reasons[0].find("immortal"), std::string::npos);
}

TEST(LibraryRules, DetectorClassesMatchClassesTxt) {
  const auto classes = detector_classes();
  ASSERT_EQ(classes.size(), 14u);
  for (std::size_t i = 0; i < classes.size(); ++i) EXPECT_EQ(classes[i].index, int(i));
  EXPECT_EQ(classes[4].beast, Beast::hai_ma);  // the file swaps hai ma / tian ma against the row order
  EXPECT_EQ(classes[5].beast, Beast::tian_ma);
  EXPECT_EQ(classes[6].beast, Beast::xia_yu);
  EXPECT_EQ(classes[7].beast, Beast::suan_ni);
  EXPECT_EQ(classes[10].beast, Beast::xing_shi);
  EXPECT_EQ(classes[11].category, Category::chui_shou);
  EXPECT_EQ(classes[12].category, Category::wen_shou);
  EXPECT_EQ(classes[13].category, Category::tao_shou);
  std::set<Beast> beasts;
  for (const auto& c : classes)
    if (c.category == Category::zou_shou) {
      EXPECT_TRUE(beasts.insert(c.beast).second);
    }
  EXPECT_EQ(beasts.size(), 11u);  // the immortal and the ten beasts, once each
}

TEST(LibraryRules, DetectorClassesAgainstTheRealFile) {
  JISHOU_REQUIRE_SHARED(shared);
  std::istringstream in(read_file(shared / "data/ridge-beast-annotations/classes.txt"));
  std::string line;
  int rows = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    int index;
    std::string hanzi, pinyin;
    ls >> index >> hanzi >> pinyin;
    ASSERT_LT(index, 14);
    EXPECT_EQ(detector_classes()[index].label, pinyin);
    EXPECT_EQ(detector_classes()[index].hanzi, hanzi);
    ++rows;
  }
  EXPECT_EQ(rows, 14);
}

TEST(LibraryRules, LodTolerances) {
  const std::pair<int, double> want[] = {{100, 0.05}, {200, 0.02}, {300, 0.02}, {400, 0.01}, {500, 0.005}};
  ASSERT_EQ(lod_tolerance_table().size(), 5u);
  for (const auto& [lod, tol] : want) EXPECT_DOUBLE_EQ(lod_tolerance_m(lod), tol);
  EXPECT_THROW(lod_tolerance_m(250), DataError);
}

TEST(LibraryRules, ProportionRulesOnBoxes) {
  const ProportionRule& zs = proportion_rule_for(Category::zou_shou);
  EXPECT_TRUE(check_proportions(zs, box(0.1, 0.3, 0.2)).ok);    // 0.5 : 1
  EXPECT_TRUE(check_proportions(zs, box(0.4 * 0.951, 0.3, 1.0)).ok);   // just inside -5 %
  const RuleCheck low = check_proportions(zs, box(0.4 * 0.945, 0.3, 1.0));
  EXPECT_FALSE(low.ok);
  EXPECT_NE(low.reasons.at(0).find("extent x/z"), std::string::npos) << low.reasons[0];
  EXPECT_FALSE(check_proportions(zs, box(0.6 * 1.06, 0.3, 1.0)).ok);
  const ProportionRule& ts = proportion_rule_for(Category::tao_shou);
  EXPECT_TRUE(check_proportions(ts, box(1.4, 1.0, 1.0)).ok);
  const RuleCheck thick = check_proportions(ts, box(1.4, 1.2, 1.0));
  EXPECT_FALSE(thick.ok);
  EXPECT_NE(thick.reasons.at(0).find("extent y/z"), std::string::npos);
  EXPECT_TRUE(check_proportions(proportion_rule_for(Category::wen_shou), box(0.7, 0.4, 1.0)).ok);
  EXPECT_FALSE(check_proportions(proportion_rule_for(Category::wen_shou), box(1.0, 0.4, 1.0)).ok);
  EXPECT_TRUE(check_proportions(proportion_rule_for(Category::chui_shou), box(1.1, 0.4, 1.0)).ok);
  EXPECT_FALSE(check_proportions(proportion_rule_for(Category::chui_shou), box(1.4, 0.4, 1.0)).ok);
  EXPECT_TRUE(check_proportions(proportion_rule_for(Category::other), box(5, 0.1, 1)).ok);
  EXPECT_EQ(find_proportion_rule("tao_shou"), &ts);
  EXPECT_EQ(find_proportion_rule("nonsense"), nullptr);
}

TEST(Catalogue, CategoryFollowsTheCode) {
  EXPECT_EQ(category_for_code(parse_code("DHRDEWS01")), Category::wen_shou);
  EXPECT_EQ(category_for_code(parse_code("DHRDEZS01")), Category::zou_shou);
  EXPECT_EQ(category_for_code(parse_code("DHRDECS01")), Category::chui_shou);
  EXPECT_EQ(category_for_code(parse_code("DHRDETS01")), Category::tao_shou);
  EXPECT_EQ(category_for_code(parse_code("DHRDEDO01")), Category::other);
  EXPECT_EQ(category_for_code(parse_code("DHRTIGT01")), Category::other);
}

TEST(Catalogue, RoundTrip) {
  test::TempDir dir;
  const Library lib = small_library(dir.path());
  const Library back = load_library(dir.path());
  EXPECT_EQ(back.name, "test library");
  ASSERT_EQ(back.entries.size(), lib.entries.size());
  for (std::size_t i = 0; i < lib.entries.size(); ++i)
    EXPECT_EQ(entry_to_json(back.entries[i]), entry_to_json(lib.entries[i])) << i;
  ASSERT_NE(back.find("SHRDETS01"), nullptr);
  EXPECT_EQ(back.find("SHRDETS01")->names.hanzi, "测试");
  EXPECT_EQ(back.find("SARDEZS01")->beast, Beast::dragon);
  EXPECT_EQ(back.find("SARDEZS99"), nullptr);
  // Saving what was loaded gives the same bytes.
  const std::string before = read_file(dir / kCatalogueFile);
  save_library(back);
  EXPECT_EQ(read_file(dir / kCatalogueFile), before);
  EXPECT_TRUE(validate_library(dir.path()).ok());
}

TEST(Catalogue, LoadMeshChecksHashAndConvertsUnitsAndUpAxis) {
  test::TempDir dir;
  Library lib = small_library(dir.path());
  const Mesh m = load_mesh(lib, lib.entries[1]);
  const auto [lo, hi] = m.local_bounds();
  EXPECT_NEAR(hi.x() - lo.x(), 0.42, 1e-6);
  // The same box stored in centimetres with +y up: load_mesh returns metres, z up.
  Mesh yup;
  for (const auto& v : box(0.42, 0.3, 0.3).vertices) yup.vertices.emplace_back(v.x(), v.z(), -v.y());
  yup.faces = box(1, 1, 1).faces;
  write_box(dir / "meshes/cm.ply", yup, 100.0);
  Entry e = lib.entries[1];
  e.units = "cm";
  e.up_axis = "+y";
  e.mesh = "meshes/cm.ply";
  e.sha256 = sha256_file_hex(dir / "meshes/cm.ply");
  const Mesh c = load_mesh(lib, e);
  const auto [clo, chi] = c.local_bounds();
  EXPECT_NEAR(chi.x() - clo.x(), 0.42, 1e-6);
  EXPECT_NEAR(chi.y() - clo.y(), 0.3, 1e-6);
  EXPECT_NEAR(chi.z() - clo.z(), 0.3, 1e-6);
  EXPECT_NEAR(clo.z(), 0.0, 1e-6);  // base stays at z = 0
  e.sha256[0] = e.sha256[0] == '0' ? '1' : '0';
  try {
    load_mesh(lib, e);
    FAIL();
  } catch (const DataError& err) {
    EXPECT_NE(std::string(err.what()).find("cm.ply"), std::string::npos);
    EXPECT_NE(std::string(err.what()).find("SHA-256"), std::string::npos);
  }
}

TEST(Catalogue, SchemaErrorsNameTheFileTheEntryAndTheField) {
  test::TempDir dir;
  small_library(dir.path());
  const json good = read_catalogue(dir.path());
  auto with = [&](const std::function<void(json&)>& edit) {
    json j = good;
    edit(j);
    write_catalogue(dir.path(), j);
  };
  with([](json& j) { j["entries"][1]["colour"] = "red"; });
  expect_load_error(dir.path(), {"entry 2 (SHRDETS01)", "unknown field 'colour'"});
  with([](json& j) { j["entries"][0]["lod"] = "300"; });
  expect_load_error(dir.path(), {"entry 1 (SARDEZS01)", "'lod' must be an integer"});
  with([](json& j) { j["entries"][0]["lod"] = 250; });
  expect_load_error(dir.path(), {"lod 250 is not one of"});
  with([](json& j) { j["entries"][0]["nominal_size_m"] = -1; });
  expect_load_error(dir.path(), {"nominal_size_m -1"});
  with([](json& j) { j["entries"][0].erase("beast"); });
  expect_load_error(dir.path(), {"needs 'beast'"});
  with([](json& j) { j["entries"][1]["beast"] = "lion"; });
  expect_load_error(dir.path(), {"only for zou shou"});
  with([](json& j) { j["entries"][1]["category"] = "wen_shou"; });
  expect_load_error(dir.path(), {"category 'wen_shou' does not match the code's component TS"});
  with([](json& j) { j["entries"][2]["sha256"] = "ABC"; });
  expect_load_error(dir.path(), {"entry 3 (SHRTIGT01)", "sha256 must be 64 lower-case hex digits"});
  with([](json& j) { j["entries"][2]["units"] = "inch"; });
  expect_load_error(dir.path(), {"units 'inch'"});
  with([](json& j) { j["entries"][2]["up_axis"] = "-z"; });
  expect_load_error(dir.path(), {"up_axis '-z'"});
  with([](json& j) { j["entries"][0]["proportion_rule"] = "none"; });
  expect_load_error(dir.path(), {"proportion_rule 'none' must be 'zou_shou'"});
  with([](json& j) { j["entries"][0]["code"] = "SARDEZS00"; });
  expect_load_error(dir.path(), {"entry 1 (SARDEZS00)", "flow code '00'"});
  with([](json& j) { j["entries"][0].erase("mesh"); });
  expect_load_error(dir.path(), {"field 'mesh' is missing"});
  with([](json& j) { j["entries"] = json::object(); });
  expect_load_error(dir.path(), {"'entries' must be an array"});
  with([](json& j) { j["format"] = "something"; });
  expect_load_error(dir.path(), {"'format' must be"});
  with([](json& j) { j["schema_version"] = 2; });
  expect_load_error(dir.path(), {"'schema_version' must be 1"});
  with([](json& j) { j["entries"][0] = 42; });
  expect_load_error(dir.path(), {"entry 1", "must be a JSON object"});
  // Truncated and empty files.
  const std::string text = good.dump(2);
  for (std::size_t cut : {std::size_t(0), std::size_t(1), text.size() / 2, text.size() - 2}) {
    test::write_bytes(dir / kCatalogueFile, text.substr(0, cut));
    expect_load_error(dir.path(), {"not valid JSON"});
  }
  test::write_bytes(dir / kCatalogueFile, "[1, 2]");
  expect_load_error(dir.path(), {"top level must be a JSON object"});
  fs::remove(dir / kCatalogueFile);
  EXPECT_THROW(load_library(dir.path()), MissingInput);
  EXPECT_THROW(load_library(dir / "absent"), MissingInput);
}

TEST(Validate, TamperedHash) {
  test::TempDir dir;
  small_library(dir.path());
  std::string bytes = read_file(dir / "meshes/SHRDETS01.ply");
  bytes[bytes.size() - 5] ^= 0x10;  // one bit of one face index
  test::write_bytes(dir / "meshes/SHRDETS01.ply", bytes);
  expect_issue(dir.path(), IssueKind::hash_mismatch, {"SHRDETS01.ply", "SHA-256", "SHRDETS01"});
  EXPECT_EQ(validate_library(dir.path()).issues.size(), 1u);  // the other two are fine
}

TEST(Validate, BrokenMeshFiles) {
  test::TempDir dir;
  small_library(dir.path());
  json j = read_catalogue(dir.path());
  const std::string full = read_file(dir / "meshes/SHRDETS01.ply");
  const std::string broken[] = {"", "not a ply file at all", full.substr(0, full.size() / 2),
                                "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n",  // points only
                                "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                                "0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n"};
  for (const std::string& bytes : broken) {
    test::write_bytes(dir / "meshes/SHRDETS01.ply", bytes);
    j["entries"][1]["sha256"] = sha256_hex(bytes);  // the hash matches: the content itself is bad
    write_catalogue(dir.path(), j);
    expect_issue(dir.path(), IssueKind::broken_mesh, {"SHRDETS01.ply"});
  }
  fs::remove(dir / "meshes/SHRDETS01.ply");
  expect_issue(dir.path(), IssueKind::missing_mesh, {"SHRDETS01.ply", "missing"});
}

TEST(Validate, DuplicateAndBadCodes) {
  test::TempDir dir;
  small_library(dir.path());
  json j = read_catalogue(dir.path());
  j["entries"].push_back(j["entries"][0]);
  write_catalogue(dir.path(), j);
  expect_issue(dir.path(), IssueKind::duplicate_code, {"catalogue.json", "entry 4 (SARDEZS01)", "duplicate code"});
  EXPECT_THROW(load_library(dir.path()), DataError);
  j["entries"][3]["code"] = "SXRDEZS02";
  write_catalogue(dir.path(), j);
  expect_issue(dir.path(), IssueKind::bad_code, {"catalogue.json", "entry 4 (SXRDEZS02)", "roof type 'SX'"});
}

TEST(Validate, MeshPathsThatLeaveTheLibrary) {
  test::TempDir root;
  const fs::path dir = root / "lib";
  small_library(dir);
  json j = read_catalogue(dir);
  write_box(root / "outside.ply", box(0.18, 0.1, 0.1));
  j["entries"][2]["sha256"] = sha256_file_hex(root / "outside.ply");
  j["entries"][2]["mesh"] = "../outside.ply";
  write_catalogue(dir, j);
  expect_issue(dir, IssueKind::path_escape, {"'../outside.ply' leaves the library folder"});
  j["entries"][2]["mesh"] = "meshes/../../outside.ply";
  write_catalogue(dir, j);
  expect_issue(dir, IssueKind::path_escape, {"leaves the library folder"});
  j["entries"][2]["mesh"] = (root / "outside.ply").string();
  write_catalogue(dir, j);
  expect_issue(dir, IssueKind::path_escape, {"is absolute"});
  // A symbolic link inside the folder that points outside it.
  fs::create_symlink(root / "outside.ply", dir / "meshes/link.ply");
  j["entries"][2]["mesh"] = "meshes/link.ply";
  write_catalogue(dir, j);
  expect_issue(dir, IssueKind::path_escape, {"meshes/link.ply", "symbolic link"});
  const Library lib = load_library(dir);  // the catalogue itself is well formed
  EXPECT_THROW(load_mesh(lib, lib.entries[2]), DataError);
}

TEST(Validate, StretchedMeshBreaksItsRule) {
  test::TempDir dir;
  small_library(dir.path());
  json j = read_catalogue(dir.path());
  write_box(dir / "meshes/SARDEZS01.ply", box(0.2, 0.08, 0.2));  // x/z = 1.0, zou shou wants 0.4-0.6
  j["entries"][0]["sha256"] = sha256_file_hex(dir / "meshes/SARDEZS01.ply");
  write_catalogue(dir.path(), j);
  expect_issue(dir.path(), IssueKind::proportion, {"SARDEZS01", "proportion rule zou_shou", "1.000"});
  const ValidationReport rep = validate_library(dir.path());
  EXPECT_EQ(rep.entries_checked, 3u);
  EXPECT_TRUE(rep.has(IssueKind::proportion));
  EXPECT_FALSE(rep.has(IssueKind::hash_mismatch));
}

TEST(Validate, NominalSizeMustMatchTheMesh) {
  test::TempDir dir;
  small_library(dir.path());
  json j = read_catalogue(dir.path());
  j["entries"][2]["nominal_size_m"] = 0.25;  // the mesh is 0.18 m long
  write_catalogue(dir.path(), j);
  expect_issue(dir.path(), IssueKind::nominal_size, {"SHRTIGT01", "0.1800 m"});
}

TEST(Validate, BadCatalogueIsReportedNotThrown) {
  test::TempDir dir;
  small_library(dir.path());
  test::write_bytes(dir / kCatalogueFile, "{\"format\": ");
  const ValidationReport rep = validate_library(dir.path());
  EXPECT_FALSE(rep.ok());
  EXPECT_TRUE(rep.has(IssueKind::catalogue));
  const ValidationReport none = validate_library(dir / "absent");
  EXPECT_TRUE(none.has(IssueKind::catalogue));
}

TEST(Import, AddsAConvertedHashedEntry) {
  test::TempDir dir;
  small_library(dir.path());
  // An OBJ file (converted to binary PLY on import), a zou shou lion of 0.3 m.
  const fs::path obj = dir / "lion.obj";
  test::write_bytes(obj, test::obj_text(box(0.15, 0.1, 0.3)));
  ImportSpec spec;
  spec.code = "SARDEZS02";
  spec.beast = Beast::lion;
  const Entry e = import_template(dir.path(), obj, spec);
  EXPECT_EQ(e.category, Category::zou_shou);
  EXPECT_EQ(e.mesh, "meshes/SARDEZS02.ply");
  EXPECT_NEAR(e.nominal_size_m, 0.3, 1e-6);
  EXPECT_EQ(e.names.hanzi, "走兽");  // the component's table name when none is given
  EXPECT_EQ(e.sha256, sha256_file_hex(dir / e.mesh));
  const Library lib = load_library(dir.path());
  ASSERT_NE(lib.find("SARDEZS02"), nullptr);
  EXPECT_EQ(load_mesh(lib, *lib.find("SARDEZS02")).faces.size(), 12u);
  EXPECT_TRUE(validate_library(dir.path()).ok());
  // Refusals: the same code again, a broken rule, a wrong nominal size, a missing file.
  EXPECT_THROW(import_template(dir.path(), obj, spec), DataError);
  spec.code = "SHRDETS02";
  spec.beast.reset();
  try {
    import_template(dir.path(), obj, spec);
    FAIL();
  } catch (const DataError& err) {
    EXPECT_NE(std::string(err.what()).find("lion.obj"), std::string::npos);
    EXPECT_NE(std::string(err.what()).find("tao_shou"), std::string::npos);
  }
  spec.code = "SARDEZS03";
  spec.beast = Beast::phoenix;
  spec.nominal_size_m = 0.5;
  EXPECT_THROW(import_template(dir.path(), obj, spec), DataError);
  spec.nominal_size_m.reset();
  EXPECT_THROW(import_template(dir.path(), dir / "nothing.ply", spec), MissingInput);
  spec.code = "SARDEZS3";
  EXPECT_THROW(import_template(dir.path(), obj, spec), CodeError);
  EXPECT_EQ(load_library(dir.path()).entries.size(), 4u);  // refused imports left the catalogue alone
}
