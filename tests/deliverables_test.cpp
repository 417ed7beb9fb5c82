// A run's deliverables end to end, each checked by a reader or validator made by others: a
// two-building complex (one with detections given and a name full of quotes, backslashes, a
// newline and hanzi; one found from the cloud alone, with its roof body) run once, then roof.glb
// through the Khronos glTF-Validator, roof.ifc through web-ifc plus the STEP reference and
// attribute-count checks, roof.city.json (each and the complex's) through the official CityJSON
// 2.0.2 schemas with ajv, viewer.html in headless Chromium, the CSV parsed back, the reports and
// their pictures; then bad input (a crs that is no EPSG code, missing viewer assets).
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <cstring>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "library/atomic_file.hpp"
#include "library/catalogue.hpp"
#include "tests/test_support.hpp"

namespace jishou {
namespace {
namespace fs = std::filesystem;
using test::run_cli;
using test::TempDir;

const fs::path kSource = fs::path(__FILE__).parent_path().parent_path();
// TOML of the awkward name, and the text it stands for.
constexpr const char* kNameToml = R"("Hall \"Q\" \\ back\nslash 太和殿 🐉")";
constexpr const char* kNameText = "Hall \"Q\" \\ back\nslash 太和殿 🐉";

bool have_node() { return std::system("node --version > /dev/null 2>&1") == 0; }
int node(const std::string& script, const std::string& args) {
  const std::string cmd = fmt::format("node '{}' {} > /dev/null", (kSource / "tests/web" / script).string(), args);
  return std::system(cmd.c_str());
}
std::string q(const fs::path& p) { return fmt::format("'{}'", p.string()); }

// Rewrites building.toml's `key = …` line (or appends it).
void set_key(const fs::path& toml, const std::string& key, const std::string& value) {
  std::ifstream in(toml);
  std::string line, out;
  bool done = false;
  while (std::getline(in, line)) {
    if (line.rfind(key + " =", 0) == 0) {
      if (!value.empty()) out += key + " = " + value + "\n";
      done = true;
    } else {
      out += line + "\n";
    }
  }
  if (!done && !value.empty()) out += key + " = " + value + "\n";
  write_text_atomic(toml, out);
}

class Deliverables : public ::testing::Test {
 protected:
  // Made once for all of this file's test processes (test::shared_fixture); the tests only read
  // it and write what they make (expectations, screenshots) into scratch().
  static void SetUpTestSuite() {
    const auto f = test::shared_fixture("deliverables", [](const fs::path& d) -> std::string {
      const fs::path site = d / "site";
      std::string e = test::run_cli_step(fmt::format("synth --roof-type SF --grade 1 --seed 11 --no-tile-ends --id hall --out {}", q(site / "hall")));
      if (!e.empty()) return e;
      set_key(site / "hall/building.toml", "name", kNameToml);
      e = test::run_cli_step(fmt::format("synth --roof-type SH --grade 3 --seed 5 --no-tile-ends --id pavilion --out {}", q(site / "pavilion")));
      if (!e.empty()) return e;
      set_key(site / "pavilion/building.toml", "detections", "");  // found from the cloud alone
      write_text_atomic(site / "complex.toml", "name = \"site\"\nbuildings = [\"hall\", \"pavilion\"]\n");
      return test::run_cli_step(fmt::format("run {} --out {} --threads 2 --glb-scan --json", q(site / "complex.toml"), q(d / "out")),
                                d / "summary.json");
    });
    ASSERT_EQ(f.error, "");
    dir_ = f.dir;
    summary_ = nlohmann::json::parse(read_file(dir_ / "summary.json"));
    scratch_ = std::make_unique<TempDir>();
  }
  static void TearDownTestSuite() { scratch_.reset(); }
  static fs::path out() { return dir_ / "out"; }
  static fs::path scratch() { return scratch_->path(); }
  static nlohmann::json placements(const std::string& b) { return nlohmann::json::parse(read_file(out() / b / "placements.json")); }
  static fs::path dir_;
  static std::unique_ptr<TempDir> scratch_;
  static nlohmann::json summary_;
};
fs::path Deliverables::dir_;
std::unique_ptr<TempDir> Deliverables::scratch_;
nlohmann::json Deliverables::summary_;

int count_status(const nlohmann::json& p, const char* st) {
  int n = 0;
  for (const auto& c : p["components"]) n += c["status"] == st;
  return n;
}
int count_posed(const nlohmann::json& p) {
  int n = 0;
  for (const auto& c : p["components"]) n += c["status"] != "skipped" && !c["T"].is_null();
  return n;
}

TEST_F(Deliverables, EveryFileIsWritten) {
  for (const char* b : {"hall", "pavilion"})
    for (const char* f : {"placements.json", "placements.csv", "roof.glb", "roof.ifc", "roof.city.json", "report.html", "viewer.html",
                          "preview.png"})
      EXPECT_TRUE(fs::exists(out() / b / f)) << b << "/" << f;
  EXPECT_TRUE(fs::exists(out() / "report.html"));
  EXPECT_TRUE(fs::exists(out() / "roof.city.json"));
  for (const auto& e : fs::directory_iterator(out()))  // the merge's spill files are unlinked as opened
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  // The merged document holds every building's objects and vertices (it is streamed, never parsed whole).
  const auto merged = nlohmann::json::parse(read_file(out() / "roof.city.json"));
  std::size_t objects = 0, vertices = 0;
  for (const char* b : {"hall", "pavilion"}) {
    const auto one = nlohmann::json::parse(read_file(out() / b / "roof.city.json"));
    objects += one["CityObjects"].size(), vertices += one["vertices"].size();
  }
  EXPECT_EQ(merged["CityObjects"].size(), objects);
  EXPECT_EQ(merged["vertices"].size(), vertices);
  EXPECT_GT(placements("hall")["components"].size(), 5u);
  EXPECT_EQ(placements("pavilion")["detections_from"], "cloud");
  // The name with quotes, a backslash, a newline, CJK and an emoji, as TOML escapes it, read back.
  EXPECT_EQ(placements("hall")["name"], kNameText);
}

TEST_F(Deliverables, GlbPassesTheKhronosValidator) {
  ASSERT_TRUE(have_node()) << "node is not on PATH: scripts/setup.sh installs it (the validators run under it)";
  for (const char* b : {"hall", "pavilion"}) {
    const fs::path expect = scratch() / fmt::format("{}-glb-expect.json", b);
    const bool roof = std::string(b) == "pavilion";
    write_text_atomic(expect, fmt::format(R"({{"components": {}, "roof": {}, "scan": true}})", count_posed(placements(b)), roof));
    EXPECT_EQ(node("check_gltf.mjs", q(out() / b / "roof.glb") + " " + q(expect)), 0) << b;
  }
}

// The placed components' boxes in the local frame (survey − offset) from placements.json's T and
// the library's meshes: what web-ifc's geometry must cover.
nlohmann::json ifc_expectations(const nlohmann::json& p) {
  nlohmann::json comps = nlohmann::json::array();
  const auto off = p["survey_offset"];
  int placed = 0;
  for (const auto& c : p["components"]) {
    if (c["status"] != "placed") continue;
    ++placed;
    const Mesh m = load_mesh(test::starter(), *test::starter().find(c["code"].get<std::string>()));
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
      const Eigen::Vector3d v = m.vertex(i);
      Eigen::Vector3d w;
      for (int r = 0; r < 3; ++r) {
        w(r) = c["T"][r][3].get<double>() - off[std::size_t(r)].get<double>();
        for (int k = 0; k < 3; ++k) w(r) += c["T"][r][k].get<double>() * v(k);
      }
      lo = lo.cwiseMin(w), hi = hi.cwiseMax(w);
    }
    comps.push_back({{"detection", c["detection"]},
                     {"bbox_min", {lo.x(), lo.y(), lo.z()}},
                     {"bbox_max", {hi.x(), hi.y(), hi.z()}},
                     {"tolerance_m", 0.001},  // float32 geometry at tens of metres: well under a millimetre
                     {"properties", {{"code", c["code"]}, {"status", "placed"}}}});
  }
  return {{"counts", {{"IfcBuildingElementProxy", placed}, {"IfcRoof", 1}, {"IfcMapConversion", 1}, {"IfcProjectedCRS", 1}}},
          {"components", comps},
          {"crs", "EPSG:4548"}};
}

TEST_F(Deliverables, IfcReadsBackWithWebIfcAndEveryReferenceResolves) {
  ASSERT_TRUE(have_node()) << "node is not on PATH: scripts/setup.sh installs it (the validators run under it)";
  for (const char* b : {"hall", "pavilion"}) {
    const fs::path expect = scratch() / fmt::format("{}-ifc-expect.json", b);
    write_text_atomic(expect, ifc_expectations(placements(b)).dump());
    EXPECT_EQ(node("check_ifc.mjs", q(out() / b / "roof.ifc") + " " + q(expect)), 0) << b;
  }
  const std::string ifc = read_file(out() / "hall/roof.ifc");
  EXPECT_NE(ifc.find("\\X2\\592A548C6BBF\\X0\\"), std::string::npos);  // 太和殿 in the building's name
  EXPECT_EQ(ifc.find("太和殿"), std::string::npos);                       // STEP text is ASCII
}

TEST_F(Deliverables, CityJsonPassesTheOfficialSchemas) {
  JISHOU_REQUIRE_SHARED(shared);  // the checker reads the official schemas there
  ASSERT_TRUE(fs::exists(shared / "data/cityjson-schemas-2.0.2")) << shared.string() << ": no data/cityjson-schemas-2.0.2";
  ASSERT_TRUE(have_node()) << "node is not on PATH: scripts/setup.sh installs it (the validators run under it)";
  for (const char* b : {"hall", "pavilion"}) {
    const auto p = placements(b);
    nlohmann::json inst = nlohmann::json::array();
    for (const auto& c : p["components"])
      if (c["status"] == "placed")
        inst.push_back({{"id", fmt::format("{}-{}", b, c["detection"].get<std::string>())},
                        {"point", {c["T"][0][3], c["T"][1][3], c["T"][2][3]}},
                        {"tolerance_m", 0.00087}});  // half a millimetre step on each axis: √3 × 0.5 mm
    const fs::path expect = scratch() / fmt::format("{}-cj-expect.json", b);
    write_text_atomic(expect, nlohmann::json({{"buildings", 1}, {"installations", count_status(p, "placed")}, {"crs", "EPSG:4548"},
                                              {"instances", inst}}).dump());
    EXPECT_EQ(node("check_cityjson.mjs", q(out() / b / "roof.city.json") + " " + q(expect)), 0) << b;
  }
  const fs::path expect = scratch() / "complex-cj-expect.json";
  write_text_atomic(expect, nlohmann::json({{"buildings", 2}, {"crs", "EPSG:4548"}}).dump());
  EXPECT_EQ(node("check_cityjson.mjs", q(out() / "roof.city.json") + " " + q(expect)), 0);
}

TEST_F(Deliverables, ViewerLoadsInHeadlessChromium) {
  ASSERT_TRUE(have_node()) << "node is not on PATH: scripts/setup.sh installs it (the validators run under it)";
  ASSERT_EQ(std::system("command -v chromium-headless-shell > /dev/null"), 0) << "chromium-headless-shell missing: scripts/setup.sh installs it";
  const auto p = placements("hall");
  std::string first;
  for (const auto& c : p["components"])
    if (c["status"] == "placed") {
      first = c["detection"].get<std::string>();
      break;
    }
  ASSERT_FALSE(first.empty());
  const std::string cmd = fmt::format("bash '{}' {} {} {} {} > /dev/null", (kSource / "tests/web/check_viewer.sh").string(),
                                      q(out() / "hall/viewer.html"), count_posed(p), first, q(scratch() / "hall-viewer.png"));
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

TEST_F(Deliverables, ReportsCsvAndPictures) {
  const auto p = placements("hall");
  const std::string html = read_file(out() / "hall/report.html");
  EXPECT_NE(html.find("Hall &quot;Q&quot; \\ back\nslash 太和殿 🐉"), std::string::npos);
  for (const auto& c : p["components"]) {
    const std::string det = c["detection"].get<std::string>();
    EXPECT_NE(html.find("<tr id=\"" + det + "\">"), std::string::npos) << det;
    if (!c["T"].is_null()) {
      EXPECT_TRUE(fs::exists(out() / "hall/report" / (det + "_front.png"))) << det;
    }
  }
  const std::string csv = read_file(out() / "hall/placements.csv");
  std::size_t rows = 0;
  for (std::size_t at = csv.find("\r\n"); at != std::string::npos; at = csv.find("\r\n", at + 2)) ++rows;
  EXPECT_GE(rows, 1 + p["components"].size());  // a reason with a newline would add lines inside quotes only
  const std::string site = read_file(out() / "report.html");
  EXPECT_NE(site.find("href=\"hall/report.html\""), std::string::npos);
  EXPECT_NE(site.find("href=\"pavilion/report.html\""), std::string::npos);
  EXPECT_NE(site.find("<svg"), std::string::npos);
  EXPECT_EQ(summary_["buildings"], 2);
}

TEST(DeliverablesInput, CrsMustBeAnEpsgCode) {
  TempDir dir;
  const auto s = run_cli(fmt::format("synth --roof-type SF --grade 1 --seed 3 --no-tile-ends --id b --out {}", q(dir / "b")));
  ASSERT_EQ(s.exit_code, 0) << s.err;
  int n = 0;
  for (const char* bad : {"\"4548\"", "\"EPSG:\"", "\"EPSG:45x8\"", "\"EPSG:04548\"", "\"epsg:4548\"", "\"EPSG:12345678\""}) {
    set_key(dir / "b/building.toml", "crs", bad);
    const fs::path o = dir / fmt::format("o{}", n++);
    const auto r = run_cli(fmt::format("run {} --out {} --no-preview", q(dir / "b"), q(o)));
    EXPECT_EQ(r.exit_code, 65) << bad;
    EXPECT_NE(r.err.find("building.toml"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("is not an EPSG code"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(o / "b/placements.json"));
  }
}

TEST(DeliverablesInput, MissingViewerAssetsAreSaidBeforeAnyWork) {
  TempDir dir;
  const auto s = run_cli(fmt::format("synth --roof-type SF --grade 1 --seed 3 --no-tile-ends --id b --out {}", q(dir / "b")));
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const std::string cmd = fmt::format("JISHOU_WEB_DIR={} '{}' run {} --out {} > /dev/null 2> {}", q(dir / "nowhere"), test::cli_path(),
                                      q(dir / "b"), q(dir / "o2"), q(dir / "err"));
  const int st = std::system(cmd.c_str());
  EXPECT_EQ(WEXITSTATUS(st), 66);
  const std::string err = read_file(dir / "err");
  EXPECT_NE(err.find("viewer.html"), std::string::npos) << err;
  EXPECT_NE(err.find("--no-viewer"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(dir / "o2/b/placements.json"));
  const std::string ok = fmt::format("JISHOU_WEB_DIR={} '{}' run {} --out {} --no-viewer > /dev/null 2>&1", q(dir / "nowhere"),
                                     test::cli_path(), q(dir / "b"), q(dir / "o3"));
  EXPECT_EQ(WEXITSTATUS(std::system(ok.c_str())), 0);
  EXPECT_TRUE(fs::exists(dir / "o3/b/roof.ifc"));
  EXPECT_FALSE(fs::exists(dir / "o3/b/viewer.html"));
}

}  // namespace
}  // namespace jishou
