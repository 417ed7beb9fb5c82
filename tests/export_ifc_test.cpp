// roof.ifc (scheduler/export_ifc.hpp): STEP strings, GlobalIds and reals; a small building written
// mapped and baked (same bytes twice, the entities the brief asks for, no dangling reference,
// distinct GlobalIds); and the file read back by web-ifc through tests/web/check_ifc.mjs.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <sys/wait.h>

#include <nlohmann/json.hpp>

#include "library/error.hpp"
#include "scheduler/export_ifc.hpp"

namespace jishou {
namespace {
namespace fs = std::filesystem;
using Eigen::AngleAxisd;
using Eigen::Matrix3d;
using Eigen::Vector3d;

// ---------------------------------------------------------------- ifc_string

TEST(IfcString, PlainQuoteBackslash) {
  EXPECT_EQ(ifc_string("abc DEF 0-9"), "'abc DEF 0-9'");
  EXPECT_EQ(ifc_string(""), "''");
  EXPECT_EQ(ifc_string("it's"), "'it''s'");
  EXPECT_EQ(ifc_string("a\\b"), "'a\\\\b'");
}

TEST(IfcString, ControlAndNonAscii) {
  EXPECT_EQ(ifc_string("a\nb"), "'a\\X2\\000A\\X0\\b'");
  EXPECT_EQ(ifc_string("\t"), "'\\X2\\0009\\X0\\'");
  // 脊 is U+810A, 兽 U+517D: one \X2\ run for consecutive wide characters.
  EXPECT_EQ(ifc_string("脊兽"), "'\\X2\\810A517D\\X0\\'");
  EXPECT_EQ(ifc_string("龙 x"), "'\\X2\\9F99\\X0\\ x'");
  EXPECT_EQ(ifc_string("é"), "'\\X2\\00E9\\X0\\'");
  // U+1F409 🐉: 0x1F409 − 0x10000 = 0xF409 → high 0xD800 + (0xF409 >> 10) = 0xD83D, low 0xDC00 + 0x009 = 0xDC09.
  EXPECT_EQ(ifc_string("🐉"), "'\\X2\\D83DDC09\\X0\\'");
}

TEST(IfcString, InvalidUtf8Throws) {
  for (const std::string bad : {"\xff", "a\xc3", "\xc0\xaf", "\xed\xa0\x80", "\xf4\x90\x80\x80", "\xe8\x84"})
    EXPECT_THROW(ifc_string(bad), DataError) << "bytes of length " << bad.size();
}

// ---------------------------------------------------------------- ifc_guid

TEST(IfcGuid, KnownVectors) {
  EXPECT_EQ(ifc_guid("00000000000000000000000000000000"), "0000000000000000000000");
  // 128 one-bits: the first character holds 2 bits (3), the other 21 hold 6 each (63 = '$').
  EXPECT_EQ(ifc_guid("ffffffffffffffffffffffffffffffff"), "3$$$$$$$$$$$$$$$$$$$$$");
  EXPECT_EQ(ifc_guid("80000000000000000000000000000000"), "2000000000000000000000");
  EXPECT_EQ(ifc_guid("00000000000000000000000000000001"), "0000000000000000000001");
  // 0x01 23 45 67 …: bits 00|000001|001000|110100|010101|100111|… → 0 1 8 q L d …, worked on to the end.
  EXPECT_EQ(ifc_guid("0123456789abcdef0123456789abcdef"), "018qLdYQlDxm4ZHMU9gytl");
  EXPECT_EQ(ifc_guid("0123456789ABCDEF0123456789ABCDEF"), ifc_guid("0123456789abcdef0123456789abcdef"));
}

TEST(IfcGuid, AlphabetLengthDistinct) {
  const std::regex form("[0-3][0-9A-Za-z_$]{21}");
  std::set<std::string> seen;
  for (int i = 0; i < 500; ++i) {
    const std::string g = ifc_guid(stable_id_hex("key " + std::to_string(i)));
    ASSERT_EQ(g.size(), 22u);
    EXPECT_TRUE(std::regex_match(g, form)) << g;
    seen.insert(g);
  }
  EXPECT_EQ(seen.size(), 500u);
  EXPECT_THROW(ifc_guid("0123"), DataError);
  EXPECT_THROW(ifc_guid("g123456789abcdef0123456789abcdef"), DataError);
}

// ---------------------------------------------------------------- ifc_real

TEST(IfcReal, StepFormAndRoundTrip) {
  EXPECT_EQ(ifc_real(1), "1.");
  EXPECT_EQ(ifc_real(0.5), "0.5");
  EXPECT_EQ(ifc_real(-0.0), "0.");
  EXPECT_EQ(ifc_real(1e-5), "0.00001");
  EXPECT_EQ(ifc_real(4400000.1234), "4400000.1234");
  EXPECT_EQ(ifc_real(1e300), "1.E+300");
  EXPECT_EQ(ifc_real(-2.5e-30), "-2.5E-30");
  EXPECT_THROW(ifc_real(std::nan("")), DataError);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-5e6, 5e6);
  for (int i = 0; i < 1000; ++i) {
    const double v = u(rng) * (i % 3 ? 1 : 1e-9);
    const std::string t = ifc_real(v);
    EXPECT_NE(t.find('.'), std::string::npos) << t;
    EXPECT_EQ(std::strtod(t.c_str(), nullptr), v) << t;  // every bit survives
  }
}

// ---------------------------------------------------------------- a building

Mesh unit_box() {  // [0,1]³, 12 outward triangles: closed
  Mesh m;
  for (int i = 0; i < 8; ++i) m.vertices.emplace_back(float(i & 1), float((i >> 1) & 1), float((i >> 2) & 1));
  m.faces = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
             {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return m;
}

Mesh tetrahedron() {  // a non-zero origin, so vertex(i) = origin + vertices[i] matters
  Mesh m;
  m.origin = Vector3d(0.25, 0, 0);
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  m.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return m;
}

Mesh gable_body(const Vector3d& origin) {  // a closed gable prism 6 × 4 m, ridge 1.5 m up
  Mesh m;
  m.origin = origin;
  m.vertices = {{0, 0, 0}, {6, 0, 0}, {6, 4, 0}, {0, 4, 0}, {0, 2, 1.5f}, {6, 2, 1.5f}};
  m.faces = {{0, 2, 1}, {0, 3, 2}, {0, 1, 5}, {0, 5, 4}, {3, 4, 5}, {3, 5, 2}, {0, 4, 3}, {1, 2, 5}};
  return m;
}

ComponentOutcome outcome(const std::string& det, const std::string& code, ComponentStatus st, bool pose,
                         const Matrix3d& R, const Vector3d& s, const Vector3d& t) {
  ComponentOutcome c;
  c.detection = det, c.code = code, c.status = st, c.has_pose = pose, c.cls = "wenshou", c.confidence = 0.875;
  c.scale = s, c.rms_m = 0.0042, c.coverage = 0.93, c.lod = 300;
  c.T.topLeftCorner<3, 3>() = R * s.asDiagonal();  // T's linear part is R·diag(scale)
  c.T.topRightCorner<3, 1>() = t;
  return c;
}

// The building of these tests: three placed fits, one rejected, one placed without a pose.
struct Fixture {
  Library lib;
  Mesh box = unit_box(), tet = tetrahedron(), body;
  std::vector<ComponentOutcome> comps;
  ExportBuilding b;

  Fixture() {
    Entry ws;
    ws.code = "DHRDEWS01", ws.names = {"main-ridge beast", "wenshou", "吻兽"}, ws.category = Category::wen_shou;
    Entry zs;
    zs.code = "DHRDEZS01", zs.names = {"dragon", "long", "龙"}, zs.category = Category::zou_shou, zs.beast = Beast::dragon;
    lib.entries = {ws, zs};
    const Vector3d o(500000, 4400000, 50);
    const Matrix3d Rz = AngleAxisd(0.5, Vector3d::UnitZ()).toRotationMatrix();
    const Matrix3d Rd = AngleAxisd(0.7, Vector3d(1, 1, 1).normalized()).toRotationMatrix();
    const Matrix3d Rx = AngleAxisd(M_PI / 2, Vector3d::UnitX()).toRotationMatrix();
    comps = {outcome("d1", "DHRDEWS01", ComponentStatus::placed, true, Rz, {0.5, 0.8, 1.2}, o + Vector3d(1.2345, 2.3456, 4.5678)),
             outcome("d2", "DHRDEZS01", ComponentStatus::placed, true, Rd, {0.3, 0.3, 0.6}, o + Vector3d(-2.5, 0.75, 4.0)),
             outcome("d3", "DHRDEWS01", ComponentStatus::placed, true, Rx, {1.0, 2.0, 0.5}, o + Vector3d(5.0001, -3.2, 4.5)),
             outcome("d4", "DHRDEZS01", ComponentStatus::rejected, true, Rz, {1, 1, 1}, o),
             outcome("d5", "DHRDEZS01", ComponentStatus::placed, false, Rz, {1, 1, 1}, o)};
    body = gable_body(o + Vector3d(-1, -1, 3));
    b.id = "b7";
    b.name = "Hall \"of\" 'Supreme' \\ Harmony\n太和殿 🐉";
    b.roof_type = "DH", b.grade = 9, b.crs = "EPSG:4547", b.offset = o;
    b.components = comps;
    b.lib = &lib;
    b.mesh = [this](const std::string& code) -> const Mesh& { return code == "DHRDEWS01" ? box : tet; };
    b.roof_body = &body;
    b.roof_form = "gable_hip";
    b.ridges = {{"main", {o + Vector3d(-1, 1, 4.5), o + Vector3d(5, 1, 4.5)}},
                {"hip", {o + Vector3d(-1, 1, 4.5), o + Vector3d(-0.5, 0, 4), o + Vector3d(-1, -1, 3)}}};
  }
};

// Lines of the DATA section of one entity type ("IFCROOF").
int count(const std::string& text, const std::string& type) {
  const std::regex re("\\n#\\d+=" + type + "\\(");
  return int(std::distance(std::sregex_iterator(text.begin(), text.end(), re), std::sregex_iterator()));
}

// The DATA lines: numbered #1… in order, every reference to an earlier line, GlobalIds distinct.
void expect_well_formed(const std::string& text, std::size_t rooted) {
  std::istringstream in(text.substr(text.find("DATA;\n") + 6));
  std::string line;
  long expected = 1;
  std::set<std::string> guids;
  const std::regex id_re("^#(\\d+)=[A-Z0-9]+\\((.*)\\);$"), ref_re("#(\\d+)"), guid_re("^'([0-9A-Za-z_$]{22})',\\$,");
  while (std::getline(in, line) && line != "ENDSEC;") {
    std::smatch m;
    ASSERT_TRUE(std::regex_match(line, m, id_re)) << line;
    ASSERT_EQ(std::stol(m[1]), expected) << line;
    const std::string args = m[2];
    for (auto it = std::sregex_iterator(args.begin(), args.end(), ref_re); it != std::sregex_iterator(); ++it)
      EXPECT_LT(std::stol((*it)[1]), expected) << line;
    if (std::smatch g; std::regex_search(args, g, guid_re)) {
      EXPECT_TRUE(guids.insert(g[1]).second) << line;
    }
    ++expected;
  }
  EXPECT_EQ(guids.size(), rooted);
}

// Rooted entities: project site building storey roof, 3 components with a pset and its relation each,
// 2 building psets with relations, 4 aggregations, 1 containment.
constexpr std::size_t kRooted = 5 + 3 * 3 + 2 * 2 + 4 + 1;

TEST(IfcText, SameBytesAndWellFormed) {
  Fixture f;
  const std::string a = ifc_text(f.b), again = ifc_text(f.b);
  EXPECT_EQ(a, again);
  expect_well_formed(a, kRooted);
  EXPECT_EQ(a.rfind("ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('ViewDefinition [ReferenceView_V1.2]'),'2;1');\n", 0), 0u);
  EXPECT_NE(a.find("FILE_SCHEMA(('IFC4'));"), std::string::npos);
  IfcSettings later;
  later.timestamp = "2024-05-01T12:00:00";
  EXPECT_NE(ifc_text(f.b, later).find("'2024-05-01T12:00:00'"), std::string::npos);
}

TEST(IfcText, MappedEntities) {
  Fixture f;
  const std::string t = ifc_text(f.b);
  const std::map<std::string, int> want = {
      {"IFCPROJECT", 1}, {"IFCSITE", 1}, {"IFCBUILDING", 1}, {"IFCBUILDINGSTOREY", 1}, {"IFCROOF", 1},
      {"IFCBUILDINGELEMENTPROXY", 3}, {"IFCREPRESENTATIONMAP", 2}, {"IFCMAPPEDITEM", 3},
      {"IFCCARTESIANTRANSFORMATIONOPERATOR3DNONUNIFORM", 3}, {"IFCTRIANGULATEDFACESET", 3}, {"IFCPOLYLINE", 2},
      {"IFCPROPERTYSET", 5}, {"IFCRELDEFINESBYPROPERTIES", 5}, {"IFCRELAGGREGATES", 4},
      {"IFCRELCONTAINEDINSPATIALSTRUCTURE", 1}, {"IFCMAPCONVERSION", 1}, {"IFCPROJECTEDCRS", 1},
      {"IFCGEOMETRICREPRESENTATIONCONTEXT", 1}, {"IFCGEOMETRICREPRESENTATIONSUBCONTEXT", 2}, {"IFCSIUNIT", 4}};
  for (const auto& [type, n] : want) EXPECT_EQ(count(t, type), n) << type;
  EXPECT_NE(t.find("'d1 DHRDEWS01'"), std::string::npos);
  EXPECT_EQ(t.find("'d4 "), std::string::npos);  // rejected: not geometry
  EXPECT_EQ(t.find("'d5 "), std::string::npos);  // placed without a pose: skipped
  EXPECT_NE(t.find(ifc_string(f.b.name)), std::string::npos);
  EXPECT_NE(t.find("'Hall \"of\" ''Supreme'' \\\\ Harmony\\X2\\000A592A548C6BBF\\X0\\ \\X2\\D83DDC09\\X0\\'"), std::string::npos);
  EXPECT_NE(t.find(".HIPPED_GABLE_ROOF."), std::string::npos);
  EXPECT_NE(t.find("IFCMAPCONVERSION(#8,#"), std::string::npos);
  EXPECT_NE(t.find(",500000.,4400000.,50.,1.,0.,1.);"), std::string::npos);
  // The local origin of d1 is T's translation − offset, every bit of it in the text.
  const Vector3d p = local_transform(f.comps[0], f.b.offset).topRightCorner<3, 1>();
  EXPECT_NEAR(p.x(), 1.2345, 1e-9);
  const std::string origin = "IFCCARTESIANPOINT((" + ifc_real(p.x()) + "," + ifc_real(p.y()) + "," + ifc_real(p.z()) + "))";
  EXPECT_NE(t.find(origin), std::string::npos) << origin;
  EXPECT_NE(t.find("IFCPROPERTYSINGLEVALUE('rms_m',$,IFCLENGTHMEASURE(0.0042),$)"), std::string::npos);
}

TEST(IfcText, BakedDiffersAsSpecified) {
  Fixture f;
  IfcSettings baked;
  baked.baked = true;
  const std::string m = ifc_text(f.b), t = ifc_text(f.b, baked);
  EXPECT_NE(m, t);
  expect_well_formed(t, kRooted);
  EXPECT_EQ(count(t, "IFCREPRESENTATIONMAP"), 0);
  EXPECT_EQ(count(t, "IFCMAPPEDITEM"), 0);
  EXPECT_EQ(count(t, "IFCCARTESIANTRANSFORMATIONOPERATOR3DNONUNIFORM"), 0);
  EXPECT_EQ(count(t, "IFCTRIANGULATEDFACESET"), 3 + 1);  // one per instance and the roof
  EXPECT_EQ(count(t, "IFCBUILDINGELEMENTPROXY"), 3);
  EXPECT_EQ(count(t, "IFCPROPERTYSET"), 5);
}

TEST(IfcText, WithoutCrsOrBody) {
  Fixture f;
  f.b.crs.clear();
  f.b.roof_body = nullptr;
  f.b.roof_form.clear();
  const std::string t = ifc_text(f.b);
  expect_well_formed(t, kRooted);
  EXPECT_EQ(count(t, "IFCMAPCONVERSION"), 0);
  EXPECT_EQ(count(t, "IFCPROJECTEDCRS"), 0);
  EXPECT_NE(t.find("IFCPROPERTYSINGLEVALUE('CRS',$,IFCLABEL('none'),$)"), std::string::npos);
  EXPECT_NE(t.find("IFCPROPERTYSINGLEVALUE('SurveyOffsetY',$,IFCLENGTHMEASURE(4400000.),$)"), std::string::npos);
  EXPECT_EQ(count(t, "IFCPOLYLINE"), 0);             // ridges go with the body only
  EXPECT_EQ(count(t, "IFCTRIANGULATEDFACESET"), 2);  // the two templates
  EXPECT_TRUE(std::regex_search(t, std::regex("IFCROOF\\('[^']{22}',\\$,'roof',\\$,\\$,#\\d+,\\$,'DH',\\.NOTDEFINED\\.\\)")));
}

TEST(IfcText, RoofForms) {
  const std::map<std::string, std::string> want = {{"hip", ".HIP_ROOF."}, {"gable", ".GABLE_ROOF."},
                                                   {"gable_hip", ".HIPPED_GABLE_ROOF."}, {"pyramid", ".PAVILION_ROOF."},
                                                   {"", ".NOTDEFINED."}, {"dome", ".USERDEFINED."}};
  for (const auto& [form, type] : want) {
    Fixture f;
    f.b.roof_form = form;
    const std::string t = ifc_text(f.b);
    EXPECT_NE(t.find("," + type + ");"), std::string::npos) << form;
    if (form == "dome") {  // USERDEFINED names the form in ObjectType
      EXPECT_NE(t.find("'roof',$,'dome',"), std::string::npos);
    }
  }
}

TEST(IfcText, BadInputIsDataError) {
  Fixture f;
  f.comps[2].detection = "d1";  // two components with one id: one GlobalId twice
  EXPECT_THROW(ifc_text(f.b), DataError);
  Fixture g;
  g.b.name = "bad \xff name";
  try {
    ifc_text(g.b);
    ADD_FAILURE() << "no error";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("building name"), std::string::npos) << e.what();
  }
  Fixture h;
  h.comps[0].scale.x() = 0;
  EXPECT_THROW(ifc_text(h.b), DataError);
  Fixture k;
  k.box.faces.push_back({0, 1, 8});  // index beyond the 8 vertices
  EXPECT_THROW(ifc_text(k.b), DataError);
}

// ---------------------------------------------------------------- web-ifc via check_ifc.mjs

fs::path source_dir() { return fs::absolute(fs::path(__FILE__)).parent_path().parent_path(); }

bool have_node() { return std::system("command -v node >/dev/null 2>&1") == 0; }

class TempDir {
 public:
  TempDir() : path_(fs::temp_directory_path() / ("jishou_ifc_" + std::to_string(std::random_device{}()))) {
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  fs::path operator/(const std::string& n) const { return path_ / n; }

 private:
  fs::path path_;
};

void write(const fs::path& p, const std::string& bytes) { std::ofstream(p, std::ios::binary) << bytes; }
std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Runs the checker; its exit status, its stderr in `err`.
int run_check(const TempDir& dir, const fs::path& ifc, const fs::path& expect, std::string& err) {
  const std::string cmd = "node '" + (source_dir() / "tests/web/check_ifc.mjs").string() + "' '" + ifc.string() + "'" +
                          (expect.empty() ? "" : " '" + expect.string() + "'") + " >'" + (dir / "out.json").string() +
                          "' 2>'" + (dir / "err.txt").string() + "'";
  const int status = std::system(cmd.c_str());
  err = read(dir / "err.txt");
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Axis-aligned box of points given as a JSON [min, max] pair.
nlohmann::json box_json(const std::vector<Vector3d>& pts, double tol) {
  Vector3d lo = Vector3d::Constant(INFINITY), hi = -lo;
  for (const auto& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return {{"bbox_min", {lo.x(), lo.y(), lo.z()}}, {"bbox_max", {hi.x(), hi.y(), hi.z()}}, {"tolerance_m", tol}};
}

// web-ifc hands back float32 vertices (about 6e-8 relative) of shapes within ~10 m of the origin:
// under 1e-6 m of rounding; 1e-5 m leaves margin and still catches any wrong axis or scale.
constexpr double kGeometryTolerance = 1e-5;

nlohmann::json expectation(const Fixture& f, bool baked) {
  nlohmann::json e;
  e["counts"] = {{"IfcProject", 1}, {"IfcSite", 1}, {"IfcBuilding", 1}, {"IfcBuildingStorey", 1}, {"IfcRoof", 1},
                 {"IfcBuildingElementProxy", 3}, {"IfcRepresentationMap", baked ? 0 : 2}, {"IfcMappedItem", baked ? 0 : 3},
                 {"IfcMapConversion", 1}, {"IfcProjectedCRS", 1}, {"IfcPropertySet", 5}, {"IfcPolyline", 2}};
  e["crs"] = f.b.crs;
  e["offset"] = {f.b.offset.x(), f.b.offset.y(), f.b.offset.z()};
  e["building_name"] = f.b.name;  // quotes, backslash, newline, hanzi and an emoji, decoded by web-ifc
  e["components"] = nlohmann::json::array();
  for (std::size_t i : placed_instances(f.b)) {
    const ComponentOutcome& c = f.b.components[i];
    const Mesh& m = f.b.mesh(c.code);
    const Eigen::Matrix4d L = local_transform(c, f.b.offset);
    std::vector<Vector3d> pts;
    for (std::size_t v = 0; v < m.vertices.size(); ++v)
      pts.push_back(L.topLeftCorner<3, 3>() * m.vertex(v) + L.topRightCorner<3, 1>());
    nlohmann::json comp = box_json(pts, kGeometryTolerance);
    comp["detection"] = c.detection;
    const auto a = component_attributes(f.b, c);
    comp["properties"] = {{"detection", c.detection}, {"code", c.code}, {"name_hanzi", a["name_hanzi"]},
                          {"status", "placed"}, {"lod", a["lod"]}, {"scale_y", c.scale.y()}, {"rms_m", c.rms_m},
                          {"confidence", c.confidence}, {"category", a["category"]}};
    e["components"].push_back(comp);
  }
  std::vector<Vector3d> roof;
  for (std::size_t v = 0; v < f.body.vertices.size(); ++v) roof.push_back(f.body.vertex(v) - f.b.offset);
  e["roof"] = box_json(roof, kGeometryTolerance);
  return e;
}

TEST(IfcWebIfc, MappedAndBakedPassTheChecker) {
  ASSERT_TRUE(have_node()) << "node is not on PATH: scripts/setup.sh installs it (the validators run under it)";
  Fixture f;
  TempDir dir;
  for (const bool baked : {false, true}) {
    IfcSettings s;
    s.baked = baked;
    const fs::path ifc = dir / (baked ? "baked.ifc" : "mapped.ifc"), expect = dir / "expect.json";
    write(ifc, ifc_text(f.b, s));
    write(expect, expectation(f, baked).dump(1));
    std::string err;
    EXPECT_EQ(run_check(dir, ifc, expect, err), 0) << (baked ? "baked: " : "mapped: ") << err;
  }
}

TEST(IfcWebIfc, CheckerCatchesCorruption) {
  ASSERT_TRUE(have_node()) << "node is not on PATH: scripts/setup.sh installs it (the validators run under it)";
  Fixture f;
  TempDir dir;
  const std::string good = ifc_text(f.b);
  std::string err;
  write(dir / "good.ifc", good);
  ASSERT_EQ(run_check(dir, dir / "good.ifc", {}, err), 0) << err;
  // One reference pointed at an entity that does not exist.
  const std::string dangling = std::regex_replace(good, std::regex("IFCMAPPEDITEM\\(#\\d+"), "IFCMAPPEDITEM(#999999",
                                                  std::regex_constants::format_first_only);
  ASSERT_NE(dangling, good);
  write(dir / "dangling.ifc", dangling);
  EXPECT_NE(run_check(dir, dir / "dangling.ifc", {}, err), 0);
  EXPECT_NE(err.find("dangling reference #999999"), std::string::npos) << err;
  // An attribute dropped: IfcRoof without its PredefinedType.
  const std::string short_roof = std::regex_replace(good, std::regex(",\\.HIPPED_GABLE_ROOF\\."), "");
  write(dir / "short.ifc", short_roof);
  EXPECT_NE(run_check(dir, dir / "short.ifc", {}, err), 0);
  EXPECT_NE(err.find("IFCROOF has 8 attributes, IFC4 has 9"), std::string::npos) << err;
}

}  // namespace
}  // namespace jishou
