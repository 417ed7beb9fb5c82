// The deliverables' shared parts: the attribute row, stable ids, roof.glb (read back, and the
// Khronos glTF-Validator at 0 errors and warnings), placements.csv (parsed back), the report's
// escaping and reason groups, the viewer page's filling, base64, the merged CityJSON, and the
// pictures (component views, the preview's legend).
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <cstring>
#include <fstream>

#include "scheduler/component_views.hpp"
#include "scheduler/export_gltf.hpp"
#include "scheduler/export_model.hpp"
#include "scheduler/export_report.hpp"
#include "scheduler/export_viewer.hpp"
#include "scheduler/outputs.hpp"
#include "scheduler/run_exports.hpp"
#include "test_support.hpp"

namespace {
using namespace jishou;
namespace fs = std::filesystem;
using Eigen::Vector3d;

const fs::path kSource = fs::path(__FILE__).parent_path().parent_path();

// Survey-size coordinates with sub-millimetre parts: what float32 would lose.
const Vector3d kOffset(500000, 4400000, 50);

ComponentOutcome fitted(const std::string& det, const std::string& code, ComponentStatus st, double yaw, const Vector3d& scale,
                        const Vector3d& at) {
  ComponentOutcome c;
  c.detection = det;
  c.code = code;
  c.status = st;
  c.reason = st == ComponentStatus::placed ? "placed: rms 0.004 m" : "rejected: rms 0.031 m > 0.02 m, coverage 0.41";
  c.has_pose = true;
  c.T.setIdentity();
  c.T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(yaw, Vector3d::UnitZ()).toRotationMatrix() * scale.asDiagonal();
  c.T.topRightCorner<3, 1>() = at;
  c.scale = scale;
  c.rms_m = st == ComponentStatus::placed ? 0.004 : 0.031;
  c.coverage = 0.8;
  c.lod = st == ComponentStatus::placed ? 300 : 0;
  return c;
}

struct Fixture {
  std::vector<ComponentOutcome> comps;
  std::map<std::string, Mesh> meshes;
  ExportBuilding b;
  Fixture() {
    const std::string ws = test::first_code(Category::wen_shou), zs = test::first_code(Category::zou_shou);
    for (const auto& code : {ws, zs}) meshes[code] = load_mesh(test::starter(), *test::starter().find(code));
    comps.push_back(fitted("d0", ws, ComponentStatus::placed, 0.3, {1.02, 0.98, 1.01}, kOffset + Vector3d(1.2344, 2.5677, 7.0001)));
    comps.push_back(fitted("d1", zs, ComponentStatus::placed, 2.0, {1.0, 1.0, 1.05}, kOffset + Vector3d(-3.1, 0.4, 6.2)));
    comps.push_back(fitted("d2", zs, ComponentStatus::rejected, 1.0, {1.1, 1.1, 1.1}, kOffset + Vector3d(-2.0, 0.4, 6.0)));
    ComponentOutcome skipped;
    skipped.detection = "d3";
    skipped.code = zs;
    skipped.reason = "too sparse for an LoD fit: at most 12 points (need 30)";
    comps.push_back(skipped);
    b.id = "hall";
    b.name = "Hall \"of\" \\ Harmony\n太和殿";
    b.roof_type = "DH";
    b.grade = 9;
    b.crs = "EPSG:4548";
    b.offset = kOffset;
    b.components = comps;
    b.lib = &test::starter();
    b.mesh = [this](const std::string& code) -> const Mesh& { return meshes.at(code); };
  }
};

std::uint32_t u32(const std::string& s, std::size_t at) {
  std::uint32_t v = 0;
  std::memcpy(&v, s.data() + at, 4);
  return v;
}
nlohmann::json glb_json(const std::string& glb) { return nlohmann::json::parse(glb.substr(20, u32(glb, 12))); }

bool have_node() { return std::system("node --version > /dev/null 2>&1") == 0; }

TEST(ExportModel, AttributesInstancesAndIds) {
  Fixture f;
  EXPECT_EQ(placed_instances(f.b), (std::vector<std::size_t>{0, 1}));
  EXPECT_TRUE(missing_pose(f.b).empty());
  EXPECT_EQ(instanced_codes(f.b).size(), 2u);
  const auto a = component_attributes(f.b, f.comps[0]);
  EXPECT_EQ(a["code"], f.comps[0].code);
  EXPECT_EQ(a["category"], "wen_shou");
  EXPECT_FALSE(a["name_hanzi"].get<std::string>().empty());
  EXPECT_DOUBLE_EQ(a["scale_x"].get<double>(), 1.02);
  EXPECT_TRUE(component_attributes(f.b, f.comps[3])["rms_m"].is_null());  // no fit: no numbers
  // The rotation comes back orthonormal and equal to the yaw it was made with.
  const Eigen::Matrix3d R = fit_rotation(f.comps[0]);
  EXPECT_NEAR((R - Eigen::AngleAxisd(0.3, Vector3d::UnitZ()).toRotationMatrix()).norm(), 0, 1e-12);
  EXPECT_EQ(stable_id_hex(stable_key(f.b, "component", "d0")), stable_id_hex(stable_key(f.b, "component", "d0")));
  EXPECT_NE(stable_id_hex(stable_key(f.b, "component", "d0")), stable_id_hex(stable_key(f.b, "component", "d1")));
  EXPECT_EQ(stable_id_hex("x").size(), 32u);
  // A placed component without a pose is said, never drawn.
  f.comps[1].has_pose = false;
  EXPECT_EQ(missing_pose(f.b), (std::vector<std::size_t>{1}));
  EXPECT_EQ(placed_instances(f.b), (std::vector<std::size_t>{0}));
}

TEST(ExportModel, TruthVerdicts) {
  Fixture f;
  f.b.truth = {{"placed_errors_m", {{"d0", 0.0042}}}, {"misplaced_detections", {"d1"}}, {"false_placement_detections", nlohmann::json::array()}};
  EXPECT_EQ(truth_verdict(f.b, f.comps[0]).verdict, "within LoD 300");
  EXPECT_DOUBLE_EQ(truth_verdict(f.b, f.comps[0]).error_m, 0.0042);
  EXPECT_EQ(truth_verdict(f.b, f.comps[1]).verdict, "misplaced");
  EXPECT_EQ(truth_verdict(f.b, f.comps[2]).verdict, "");  // rejected: no verdict
}

TEST(Gltf, YUpRootLocalFrameAndExtras) {
  Fixture f;
  const std::string glb = roof_glb(f.b);
  ASSERT_EQ(u32(glb, 0), 0x46546C67u);
  EXPECT_EQ(u32(glb, 8), glb.size());
  const auto g = glb_json(glb);
  const auto& root = g["nodes"][0];
  EXPECT_NEAR(root["rotation"][0].get<double>(), -std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(root["rotation"][3].get<double>(), std::sqrt(0.5), 1e-15);
  EXPECT_EQ(root["extras"]["name"], f.b.name);
  const auto& comps = g["nodes"][root["children"][0].get<int>()];
  ASSERT_EQ(comps["name"], "components");
  ASSERT_EQ(comps["children"].size(), 3u);  // two placed, one rejected (with its pose); the skipped one not
  const auto off = root["extras"]["survey_offset"];
  for (std::size_t k = 0; k < 3; ++k) {
    const auto& n = g["nodes"][comps["children"][k].get<int>()];
    EXPECT_EQ(n["extras"]["detection"], f.comps[k].detection);
    EXPECT_EQ(n["extras"]["status"], to_string(f.comps[k].status));
    // The matrix (column-major) plus the offset gives T back to the double's last bits.
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) EXPECT_EQ(n["matrix"][std::size_t(4 * c + r)].get<double>(), f.comps[k].T(r, c));
      EXPECT_NEAR(n["matrix"][std::size_t(12 + r)].get<double>() + off[std::size_t(r)].get<double>(), f.comps[k].T(r, 3), 1e-9);
    }
  }
  EXPECT_EQ(roof_glb(f.b), glb);  // deterministic
}

TEST(Gltf, ScanPointsAndRoofBodyPassTheKhronosValidator) {
  ASSERT_TRUE(have_node()) << "node is not on PATH: scripts/setup.sh installs it (the validators run under it)";
  Fixture f;
  Cloud scan;
  scan.origin = kOffset;
  for (int i = 0; i < 3000; ++i) scan.points.push_back(Eigen::Vector3f(0.01f * float(i % 50), 0.02f * float(i / 50), 6.0f + 0.001f * float(i % 7)));
  Mesh body;
  body.origin = kOffset;
  body.vertices = {{-5, -5, 5}, {5, -5, 5}, {5, 5, 8}, {-5, 5, 8}};
  body.faces = {{0, 1, 2}, {0, 2, 3}};
  f.b.roof_body = &body;
  GltfSettings gs;
  gs.scan = &scan;
  gs.scan_max_points = 1000;
  const std::string glb = roof_glb(f.b, gs);
  test::TempDir dir;
  test::write_bytes(dir / "roof.glb", glb);
  test::write_bytes(dir / "expect.json", R"({"components": 3, "roof": true, "scan": true})");
  const std::string cmd = fmt::format("node '{}' '{}' '{}'", (kSource / "tests/web/check_gltf.mjs").string(),
                                      (dir / "roof.glb").string(), (dir / "expect.json").string());
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const auto g = glb_json(glb);
  for (const auto& n : g["nodes"])
    if (n.value("name", "") == "scan") {
      EXPECT_EQ(n["extras"]["points"], 1000);
    }
  // A corrupted accessor (count past its buffer view) is an error the validator reports.
  auto bad = g;
  bad["accessors"][0]["count"] = 1u << 20;
  std::string json = bad.dump();
  while (json.size() % 4) json.push_back(' ');
  std::string broken = glb.substr(0, 12);
  const std::uint32_t jl = std::uint32_t(json.size());
  broken.append(reinterpret_cast<const char*>(&jl), 4);
  broken += glb.substr(16, 4) + json + glb.substr(20 + u32(glb, 12));
  const std::uint32_t total = std::uint32_t(broken.size());
  std::memcpy(broken.data() + 8, &total, 4);
  test::write_bytes(dir / "bad.glb", broken);
  const std::string bad_cmd = fmt::format("node '{}' '{}' > /dev/null 2>&1", (kSource / "tests/web/check_gltf.mjs").string(),
                                          (dir / "bad.glb").string());
  EXPECT_NE(std::system(bad_cmd.c_str()), 0);
}

// A minimal RFC 4180 reader: rows of fields (quoted fields may hold commas, quotes, newlines).
std::vector<std::vector<std::string>> parse_csv(const std::string& s) {
  std::vector<std::vector<std::string>> rows(1);
  std::string field;
  bool quoted = false;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char ch = s[i];
    if (quoted) {
      if (ch == '"' && i + 1 < s.size() && s[i + 1] == '"') field.push_back('"'), ++i;
      else if (ch == '"') quoted = false;
      else field.push_back(ch);
    } else if (ch == '"') {
      quoted = true;
    } else if (ch == ',') {
      rows.back().push_back(field), field.clear();
    } else if (ch == '\r' && i + 1 < s.size() && s[i + 1] == '\n') {
      rows.back().push_back(field), field.clear(), rows.emplace_back(), ++i;
    } else {
      field.push_back(ch);
    }
  }
  if (rows.back().empty()) rows.pop_back();
  return rows;
}

TEST(Csv, RoundTripsAwkwardFieldsAndKeepsMillimetres) {
  Fixture f;
  f.comps[2].reason = "rejected, \"odd\"\nsecond line";
  const auto rows = parse_csv(placements_csv(f.b));
  ASSERT_EQ(rows.size(), 1 + f.comps.size());
  const auto& head = rows[0];
  for (const auto& r : rows) EXPECT_EQ(r.size(), head.size());
  auto col = [&](const std::string& name) { return std::size_t(std::find(head.begin(), head.end(), name) - head.begin()); };
  EXPECT_EQ(rows[3][col("reason")], f.comps[2].reason);
  EXPECT_EQ(rows[1][col("x")], "500001.234");
  EXPECT_NEAR(std::stod(rows[1][col("x")]), f.comps[0].T(0, 3), 0.0005);  // mm kept at survey size
  EXPECT_NEAR(std::stod(rows[1][col("y")]), f.comps[0].T(1, 3), 0.0005);
  EXPECT_EQ(rows[4][col("x")], "");  // the skipped component has no position
  EXPECT_EQ(rows[4][col("rms_m")], "");
  EXPECT_EQ(csv_field("plain"), "plain");
  EXPECT_EQ(csv_field("a,b"), "\"a,b\"");
  EXPECT_EQ(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
}

TEST(Report, EscapingReasonGroupsAndPage) {
  EXPECT_EQ(html_escape("<a href=\"x\">&'</a>"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;&lt;/a&gt;");
  EXPECT_EQ(reason_group("rms 0.031 m > 0.02 m, coverage 0.41"), "rms # m > # m, coverage #");
  EXPECT_EQ(reason_group("rms 0.027 m > 0.02 m, coverage 0.5"), reason_group("rms 0.031 m > 0.02 m, coverage 0.41"));
  EXPECT_EQ(reason_group("d12 at 1,250 points"), "d12 at # points");  // ids and codes keep their digits
  EXPECT_EQ(reason_group("no type passed (SARDEZS01: only 9 points, 3D)"), "no type passed (CODE: only # points, 3D)");
  EXPECT_EQ(reason_group("XSARDEZS01 SARDEZS012"), "XSARDEZS01 SARDEZS012");  // not codes: longer words
  EXPECT_EQ(reason_group("0.93× the grade"), "#× the grade");
  Fixture f;
  nlohmann::ordered_json pj = {{"detections_from", "given"},
                               {"size_grade", {{"grade", 1.03}, {"members", 4}}},
                               {"ridge_check", {{"rule", "immortal first"}, {"ok", false}, {"ridges", nlohmann::json::array()},
                                                {"anomalies", {"ridge azimuth 045° height +6.2 m: <dragon> before the immortal"}}}}};
  const std::string html = building_report_html(f.b, pj, {{"roof.glb", "viewer.html"}, "report"});
  EXPECT_NE(html.find("Hall &quot;of&quot; \\ Harmony\n太和殿"), std::string::npos);
  EXPECT_EQ(html.find("<dragon>"), std::string::npos);  // escaped
  EXPECT_NE(html.find("&lt;dragon&gt;"), std::string::npos);
  EXPECT_NE(html.find("src=\"report/d0_front.png\""), std::string::npos);
  EXPECT_EQ(html.find("src=\"report/d3_front.png\""), std::string::npos);  // the skipped one has no pictures
  EXPECT_NE(html.find("1.030×"), std::string::npos);
  EXPECT_NE(html.find("skipped: too sparse for an LoD fit: at most # points (need #)"), std::string::npos);
}

TEST(Viewer, Base64AndPageFilling) {
  EXPECT_EQ(base64(""), "");
  EXPECT_EQ(base64("f"), "Zg==");
  EXPECT_EQ(base64("fo"), "Zm8=");
  EXPECT_EQ(base64("foo"), "Zm9v");
  EXPECT_EQ(base64("foob"), "Zm9vYg==");
  EXPECT_EQ(base64("fooba"), "Zm9vYmE=");
  EXPECT_EQ(base64("foobar"), "Zm9vYmFy");
  EXPECT_EQ(base64(std::string("\xff\xfe\x00", 3)), "//4A");
  ViewerAssets a{"<title>{{TITLE}}</title><script id=g>{{GLB_BASE64}}</script><script>{{BUNDLE}}</script>",
                 "var s='</script>{{TITLE}}'; var t='</SCRIPT';"};
  const std::string page = viewer_html(a, "foo", "A <b> {{GLB_BASE64}}");
  EXPECT_EQ(page, "<title>A &lt;b&gt; {{GLB_BASE64}}</title><script id=g>Zm9v</script><script>var s='<\\/script>{{TITLE}}'; var t='<\\/SCRIPT';</script>");
  EXPECT_THROW(viewer_html({"{{BUNDLE}}", ""}, "", "t"), DataError);  // no title or GLB slot
  test::TempDir dir;
  EXPECT_THROW(load_viewer_assets(dir.path()), MissingInput);
}

TEST(CityJsonMerge, KeepsRealCoordinatesAcrossTransforms) {
  auto doc = [](double tx, const std::string& id, const std::string& crs) {
    nlohmann::ordered_json d = {{"type", "CityJSON"}, {"version", "2.0"},
                                {"transform", {{"scale", {0.001, 0.001, 0.001}}, {"translate", {tx, 4400000.0, 50.0}}}},
                                {"metadata", {{"referenceSystem", crs}}},
                                {"CityObjects", {{id, {{"type", "Building"}, {"geometry", {{{"type", "MultiPoint"}, {"lod", "1"}, {"boundaries", {0, 1}}}}}}}}},
                                {"vertices", {{1234, 5678, 9}, {-1, 0, 1}}}};
    return d;
  };
  const std::vector<nlohmann::ordered_json> docs = {doc(500000, "a", "x"), doc(500080, "b", "x")};
  const auto m = merge_cityjson(docs, "site");
  ASSERT_EQ(m["vertices"].size(), 4u);
  EXPECT_EQ(m["vertices"][2], nlohmann::ordered_json({80000 + 1234, 5678, 9}));  // 80 m further east, same mm
  EXPECT_EQ(m["CityObjects"]["b"]["geometry"][0]["boundaries"], nlohmann::ordered_json({2, 3}));
  const std::vector<nlohmann::ordered_json> mixed = {doc(500000, "a", "x"), doc(500080, "b", "y")};
  EXPECT_THROW(merge_cityjson(mixed, "site"), DataError);
  const std::vector<nlohmann::ordered_json> twice = {doc(500000, "a", "x"), doc(500080, "a", "x")};
  EXPECT_THROW(merge_cityjson(twice, "site"), DataError);
}

std::size_t count_pixels(const std::vector<unsigned char>& rgb, bool (*pred)(const unsigned char*)) {
  std::size_t n = 0;
  for (std::size_t i = 0; i + 2 < rgb.size(); i += 3) n += pred(&rgb[i]);
  return n;
}

TEST(Pictures, ComponentViewsShowPointsAndTemplate) {
  Fixture f;
  const ComponentOutcome& c = f.comps[0];
  const Mesh& m = f.meshes.at(c.code);
  Cloud scan;  // the template's vertices as the scan (at the fit) plus a far point outside the crop
  scan.origin = kOffset;
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    scan.points.push_back((c.T.topLeftCorner<3, 3>() * m.vertex(i) + c.T.topRightCorner<3, 1>() - kOffset).cast<float>());
  scan.points.push_back(Eigen::Vector3f(100, 100, 100));
  const FittedScene scene(f.comps, f.b.mesh);
  const ComponentViews v = render_component_views(scan, c, m, scene);
  EXPECT_EQ(v.crop_points, m.vertices.size());
  for (const auto* img : {&v.front, &v.top}) {
    ASSERT_EQ(img->size(), 128u * 128u * 3u);
    EXPECT_GT(count_pixels(*img, [](const unsigned char* p) { return p[1] > p[0] + 30 && p[1] > p[2] + 30; }), 150u);  // green
  }
  EXPECT_TRUE(render_component_views(scan, f.comps[3], m, scene).front.empty());  // no pose, no picture
  // The columns' crop is the full scan's crop.
  const CloudColumns columns(scan, 0.5);
  EXPECT_EQ(render_component_views(scan, c, m, scene, {}, &columns).front, v.front);
}

TEST(Pictures, PreviewHasTitleLegendAndSkippedMarks) {
  Fixture f;
  Cloud scan;
  scan.origin = kOffset;
  for (int i = 0; i < 200; ++i)
    for (int j = 0; j < 200; ++j) scan.points.push_back(Eigen::Vector3f(-8 + 0.08f * float(i), -8 + 0.08f * float(j), 5));
  PreviewLabels l;
  l.title = "Hall of Harmony";
  l.marks.push_back({kOffset + Vector3d(0, 0, 5), "", ComponentStatus::skipped});
  const auto rgb = render_preview(scan, f.comps, f.b.mesh, 960, 720, l);
  const auto amber = count_pixels(rgb, [](const unsigned char* p) { return p[0] > 200 && p[1] > 120 && p[1] < 200 && p[2] < 60; });
  EXPECT_GT(amber, 40u);  // the legend's swatch and the skipped mark
  const auto red = count_pixels(rgb, [](const unsigned char* p) { return p[0] > 180 && p[1] < 90 && p[2] < 90; });
  EXPECT_GT(red, 100u);  // the rejected fit and its swatch
  // The title band is light grey with dark text in it.
  const auto dark_top = [&] {
    std::size_t n = 0;
    for (int y = 0; y < 34; ++y)
      for (int x = 0; x < 300; ++x) n += rgb[3 * (std::size_t(y) * 960 + std::size_t(x))] < 80;
    return n;
  }();
  EXPECT_GT(dark_top, 50u);
}

}  // namespace
