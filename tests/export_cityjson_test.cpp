// CityJSON 2.0 export: structure, determinism, millimetre vertices, GeometryInstance placement
// (template vertex v lands at T·v), complexes, and the official schema via tests/web/check_cityjson.mjs.
#include "scheduler/export_cityjson.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <unistd.h>

#include "library/error.hpp"
#include "tests/test_support.hpp"

namespace jishou {
namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

constexpr double kScaleStep = 0.001;        // the export's millimetre vertices
constexpr double kTemplateStep = 1e-6;      // the export's micrometre template vertices
const Eigen::Vector3d kOffset(500000, 4400000, 50);
const char* const kWenShou = "DHRDEWS01";
const char* const kDragon = "SARDEZS01";

Mesh box_mesh(float lx, float ly, float lz) {
  Mesh m;
  for (int i = 0; i < 8; ++i) m.vertices.emplace_back(i & 1 ? lx : 0.f, i & 2 ? ly : 0.f, i & 4 ? lz : 0.f);
  m.faces = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
             {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return m;
}

// A tetrahedron with one degenerate triangle (a repeated corner) that the export must drop.
Mesh tetra_mesh() {
  Mesh m;
  m.origin = Eigen::Vector3d(0.01, -0.02, 0);  // template frame: the origin counts
  m.vertices = {{0, 0, 0}, {0.3f, 0, 0}, {0.1f, 0.25f, 0}, {0.12f, 0.08f, 0.4f}};
  m.faces = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {2, 0, 3}, {1, 1, 2}};
  return m;
}

Eigen::Matrix4d pose(double yaw, double pitch, const Eigen::Vector3d& scale, const Eigen::Vector3d& t) {
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY())).toRotationMatrix();
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R * scale.asDiagonal();
  T.topRightCorner<3, 1>() = t;
  return T;
}

ComponentOutcome outcome(const std::string& det, const std::string& code, ComponentStatus s, bool has_pose,
                         const Eigen::Matrix4d& T = Eigen::Matrix4d::Identity(),
                         const Eigen::Vector3d& scale = Eigen::Vector3d::Ones()) {
  ComponentOutcome c;
  c.detection = det;
  c.code = code;
  c.cls = "test";
  c.confidence = 0.9;
  c.status = s;
  c.has_pose = has_pose;
  c.T = T;
  c.scale = scale;
  c.rms_m = has_pose ? 0.004 : 0;
  c.coverage = has_pose ? 0.8 : 0;
  c.lod = s == ComponentStatus::placed ? 300 : 0;
  return c;
}

Entry entry(const std::string& code, Category c, Beast b) {
  Entry e;
  e.code = code;
  e.names = {"test " + code, "ceshi", "测试"};
  e.category = c;
  e.beast = b;
  return e;
}

// One building with everything the export meets; the ExportBuilding points into this object.
struct Scene {
  Library lib;
  std::map<std::string, Mesh> meshes;
  std::vector<ComponentOutcome> comps;
  Mesh body;
  ExportBuilding b;

  Scene(const std::string& id, const Eigen::Vector3d& offset, double shift) {
    lib.entries = {entry(kWenShou, Category::wen_shou, Beast::none), entry(kDragon, Category::zou_shou, Beast::dragon)};
    meshes[kWenShou] = box_mesh(0.4f, 0.2f, 0.5f);
    meshes[kDragon] = tetra_mesh();
    const Eigen::Vector3d o = offset + Eigen::Vector3d(shift, shift, 0);
    // Survey-size translations with sub-millimetre fractions, one below the offset (negative vertices).
    const Eigen::Vector3d s1(1.2, 0.8, 1.5), s2(0.9, 1.1, 0.7), s3(1.05, 1.05, 1.3);
    comps.push_back(outcome("d1", kWenShou, ComponentStatus::placed, true,
                            pose(0.52, 0.17, s1, o + Eigen::Vector3d(12.34567, 7.89123, 3.21049)), s1));
    comps.push_back(outcome("d2", kDragon, ComponentStatus::placed, true,
                            pose(-1.1, 0.05, s2, o + Eigen::Vector3d(3.00042, -1.00037, 1.00048)), s2));
    comps.push_back(outcome("d3", kDragon, ComponentStatus::placed, true,
                            pose(2.4, -0.2, s3, o + Eigen::Vector3d(5.49951, 2.25075, 1.7774)), s3));
    comps.push_back(outcome("d4", kDragon, ComponentStatus::rejected, true,
                            pose(0.3, 0, s2, o + Eigen::Vector3d(8, 1, 2)), s2));
    comps.push_back(outcome("d5", kWenShou, ComponentStatus::placed, false));
    comps.push_back(outcome("d6", kDragon, ComponentStatus::skipped, false));
    body.origin = o;  // a gable: two sloped quads of two triangles each (survey coordinates)
    body.vertices = {{0, 0, 0}, {10, 0, 0}, {10, 3, 2.5f}, {0, 3, 2.5f}, {0, 6, 0}, {10, 6, 0}};
    body.faces = {{0, 1, 2}, {0, 2, 3}, {3, 2, 5}, {3, 5, 4}};
    b.id = id;
    b.name = "Hall \"Taihe\" \\ east\n太和殿";
    b.roof_type = "DH";
    b.grade = 9;
    b.crs = "EPSG:4547";
    b.offset = offset;
    b.components = comps;
    b.lib = &lib;
    b.mesh = [this](const std::string& code) -> const Mesh& { return meshes.at(code); };
    b.roof_body = &body;
    b.roof_form = "hip";
  }
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;
};

Eigen::Vector3d decode(const ordered_json& doc, std::size_t i) {
  const auto& v = doc.at("vertices").at(i);
  const auto& t = doc.at("transform");
  Eigen::Vector3d p;
  for (std::size_t k = 0; k < 3; ++k)
    p(Eigen::Index(k)) = v.at(k).get<double>() * t["scale"][k].get<double>() + t["translate"][k].get<double>();
  return p;
}

// Reference point rounding: half a millimetre step per axis; template vertex rounding: half a
// micrometre per axis, stretched by at most the largest fitted scale; both over the diagonal (√3).
double instance_tolerance(const Eigen::Vector3d& scale) {
  return std::sqrt(3.0) * (0.5 * kScaleStep + 0.5 * kTemplateStep * scale.maxCoeff()) + 1e-9;
}

// Worked check: every kept template triangle corner v, put where the file says (M·v + reference
// point), lies within tolerance of T·v computed from the original mesh; degenerate faces are absent.
void expect_instance(const ordered_json& doc, const std::string& id, const ComponentOutcome& c, const Mesh& mesh) {
  SCOPED_TRACE(id);
  const auto& g = doc.at("CityObjects").at(id).at("geometry").at(0);
  ASSERT_EQ(g.at("type"), "GeometryInstance");
  const Eigen::Vector3d ref = decode(doc, g.at("boundaries").at(0).get<std::size_t>());
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) M(r, k) = g.at("transformationMatrix").at(std::size_t(r * 4 + k)).get<double>();
  EXPECT_TRUE((M.topRightCorner<3, 1>().isZero())) << "translation lives in the reference point";
  EXPECT_TRUE(M.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1)));
  const auto& gt = doc.at("geometry-templates");
  const auto& surfaces = gt.at("templates").at(g.at("template").get<std::size_t>()).at("boundaries");
  const double tol = instance_tolerance(c.scale);
  std::size_t s = 0;
  for (const auto& f : mesh.faces) {
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) continue;  // the test meshes' only degenerate kind
    ASSERT_LT(s, surfaces.size());
    const auto& ring = surfaces.at(s++).at(0);
    ASSERT_EQ(ring.size(), 3u);
    for (std::size_t k = 0; k < 3; ++k) {
      const auto& tv = gt.at("vertices-templates").at(ring.at(k).get<std::size_t>());
      const Eigen::Vector3d v(tv[0].get<double>(), tv[1].get<double>(), tv[2].get<double>());
      const Eigen::Vector3d got = M.topLeftCorner<3, 3>() * v + ref;
      const Eigen::Vector3d want = (c.T * mesh.vertex(f[k]).homogeneous()).head<3>();
      EXPECT_LE((got - want).norm(), tol) << "corner " << k << " of surface " << s - 1;
    }
  }
  EXPECT_EQ(s, surfaces.size()) << "one surface per non-degenerate face";
}

std::size_t count_type(const ordered_json& doc, const std::string& type) {
  std::size_t n = 0;
  for (const auto& [id, o] : doc.at("CityObjects").items()) n += o.at("type") == type;
  return n;
}

TEST(ExportCityjson, BuildingStructure) {
  Scene s("B1", kOffset, 0);
  const ordered_json doc = cityjson_building(s.b);
  EXPECT_EQ(doc.dump(), cityjson_building(s.b).dump()) << "same input, same bytes";
  EXPECT_EQ(doc["type"], "CityJSON");
  EXPECT_EQ(doc["version"], "2.0");
  EXPECT_EQ(doc["transform"]["scale"], ordered_json({kScaleStep, kScaleStep, kScaleStep}));
  EXPECT_EQ(doc["transform"]["translate"], ordered_json({500000.0, 4400000.0, 50.0}));
  EXPECT_EQ(doc["metadata"]["referenceSystem"], "https://www.opengis.net/def/crs/EPSG/0/4547");
  EXPECT_EQ(doc["metadata"]["title"], s.b.name);
  EXPECT_EQ(doc["metadata"]["geographicalExtent"].size(), 6u);
  for (const auto& v : doc["vertices"])
    for (const auto& x : v) EXPECT_TRUE(x.is_number_integer()) << v.dump();
  EXPECT_EQ(count_type(doc, "Building"), 1u);
  EXPECT_EQ(count_type(doc, "BuildingInstallation"), 3u) << "placed with a pose only";
  EXPECT_EQ(doc["geometry-templates"]["templates"].size(), 2u);
  const auto& bo = doc["CityObjects"]["B1"];
  EXPECT_EQ(bo["children"], ordered_json({"B1-d1", "B1-d2", "B1-d3"}));
  EXPECT_EQ(bo["attributes"]["grade"], 9);
  EXPECT_EQ(bo["attributes"]["components"], ordered_json::parse(R"({"placed":4,"rejected":1,"skipped":1})"));
  EXPECT_EQ(bo["attributes"]["placed_without_pose"], ordered_json({"d5"}));
  const auto& body = bo["geometry"].at(0);
  EXPECT_EQ(body["type"], "MultiSurface");
  EXPECT_EQ(body["boundaries"].size(), 4u);
  EXPECT_EQ(body["semantics"]["surfaces"].at(0)["type"], "RoofSurface");
  EXPECT_EQ(body["semantics"]["values"], ordered_json({0, 0, 0, 0}));
  EXPECT_EQ(doc["CityObjects"]["B1-d2"]["parents"], ordered_json({"B1"}));
  EXPECT_EQ(doc["CityObjects"]["B1-d2"]["attributes"]["code"], kDragon);
}

TEST(ExportCityjson, InstancesLandAtTv) {
  Scene s("B1", kOffset, 0);
  const ordered_json doc = cityjson_building(s.b);
  for (std::size_t i : {0u, 1u, 2u})
    expect_instance(doc, "B1-" + s.comps[i].detection, s.comps[i], s.meshes.at(s.comps[i].code));
  // The degenerate triangle of the tetrahedron is gone: 4 surfaces, not 5.
  EXPECT_EQ(doc["geometry-templates"]["templates"].at(1)["boundaries"].size(), 4u);
  EXPECT_EQ(doc["geometry-templates"]["templates"].at(0)["boundaries"].size(), 12u);
  // The extent holds every drawn point: the body's corners among them.
  const auto& e = doc["metadata"]["geographicalExtent"];
  for (std::size_t i = 0; i < s.body.vertices.size(); ++i)
    for (Eigen::Index k = 0; k < 3; ++k) {
      EXPECT_LE(e[std::size_t(k)].get<double>(), s.body.vertex(i)(k) + kScaleStep);
      EXPECT_GE(e[std::size_t(k + 3)].get<double>(), s.body.vertex(i)(k) - kScaleStep);
    }
}

TEST(ExportCityjson, NoCrsNoBodyNoGrade) {
  Scene s("B1", kOffset, 0);
  s.b.crs.clear();
  s.b.roof_body = nullptr;
  s.b.grade = -1;
  const ordered_json doc = cityjson_building(s.b);
  EXPECT_FALSE(doc["metadata"].contains("referenceSystem"));
  EXPECT_TRUE(doc["CityObjects"]["B1"]["geometry"].empty());
  EXPECT_FALSE(doc["CityObjects"]["B1"]["attributes"].contains("grade"));
  s.b.crs = "WGS84";
  EXPECT_THROW(cityjson_building(s.b), DataError);
  const ordered_json empty = cityjson_complex({}, "empty");
  EXPECT_TRUE(empty["CityObjects"].empty());
  EXPECT_FALSE(empty["metadata"].contains("geographicalExtent")) << "no vertices, no extent";
}

TEST(ExportCityjson, ComplexOfTwoOffsets) {
  Scene a("A", kOffset, 0);
  Scene b("B", kOffset + Eigen::Vector3d(300, -200, -3), 0.25);
  const ExportBuilding list[] = {a.b, b.b};
  const ordered_json doc = cityjson_complex(list, "Forbidden \"City\"");
  EXPECT_EQ(doc.dump(), cityjson_complex(list, "Forbidden \"City\"").dump());
  EXPECT_EQ(doc["transform"]["translate"], ordered_json({500000.0, 4400000.0, 50.0})) << "the first offset";
  EXPECT_EQ(doc["metadata"]["title"], "Forbidden \"City\"");
  EXPECT_EQ(count_type(doc, "Building"), 2u);
  EXPECT_EQ(count_type(doc, "BuildingInstallation"), 6u);
  EXPECT_EQ(doc["geometry-templates"]["templates"].size(), 2u) << "one template per code and mesh";
  for (std::size_t i : {0u, 1u, 2u}) {
    expect_instance(doc, "A-" + a.comps[i].detection, a.comps[i], a.meshes.at(a.comps[i].code));
    expect_instance(doc, "B-" + b.comps[i].detection, b.comps[i], b.meshes.at(b.comps[i].code));
  }
  const auto& ring = doc["CityObjects"]["B"]["geometry"].at(0)["boundaries"].at(0).at(0);
  EXPECT_LE((decode(doc, ring.at(0).get<std::size_t>()) - b.body.vertex(0)).norm(), std::sqrt(3.0) * kScaleStep / 2);
}

TEST(ExportCityjson, ComplexMixedCrsThrows) {
  Scene a("A", kOffset, 0);
  Scene b("B", kOffset, 1);
  b.b.crs = "EPSG:4490";
  const ExportBuilding list[] = {a.b, b.b};
  try {
    cityjson_complex(list, "c");
    FAIL() << "mixed crs must throw";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("EPSG:4547 (A)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("EPSG:4490 (B)"), std::string::npos) << e.what();
  }
  b.b.crs.clear();
  EXPECT_THROW(cityjson_complex(list, "c"), DataError) << "a crs and none are mixed too";
}

TEST(ExportCityjson, TemplateIndexOutOfRangeThrows) {
  Scene s("B1", kOffset, 0);
  s.meshes[kDragon].faces.push_back({0, 1, 9});
  EXPECT_THROW(cityjson_building(s.b), DataError);
}

// ---- the official schema and the structural checks, through the node checker --------------------

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("jishou_cityjson_test_" + std::to_string(::getpid()));
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
};

void write(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

int run_checker(const fs::path& file, const fs::path& expect, const fs::path& dir) {
  const fs::path script = fs::absolute(fs::path(__FILE__)).parent_path() / "web" / "check_cityjson.mjs";
  const std::string cmd = "node '" + script.string() + "' '" + file.string() + "'" +
                          (expect.empty() ? std::string() : " '" + expect.string() + "'") + " >'" +
                          (dir / "out.txt").string() + "' 2>'" + (dir / "err.txt").string() + "'";
  const int status = std::system(cmd.c_str());
  std::ifstream out(dir / "out.txt"), err(dir / "err.txt");
  std::stringstream text;
  text << out.rdbuf() << err.rdbuf();
  std::cout << file.filename().string() << ": " << text.str();
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

ordered_json expectation(const Scene& s, std::size_t buildings, std::size_t installations) {
  ordered_json e = {{"buildings", buildings}, {"installations", installations}, {"templates", 2}, {"crs", "EPSG:4547"}};
  e["instances"] = ordered_json::array();
  for (std::size_t i : {0u, 1u, 2u}) {
    const ComponentOutcome& c = s.comps[i];
    const Eigen::Vector3d t = c.T.topRightCorner<3, 1>();
    e["instances"].push_back({{"id", s.b.id + "-" + c.detection}, {"point", {t.x(), t.y(), t.z()}},
                              {"tolerance_m", std::sqrt(3.0) * kScaleStep / 2 + 1e-9}});
  }
  return e;
}

TEST(ExportCityjson, OfficialSchemaAndChecks) {
  JISHOU_REQUIRE_SHARED(shared);  // the checker reads the official schemas there
  ASSERT_TRUE(fs::exists(shared / "data/cityjson-schemas-2.0.2")) << shared.string() << ": no data/cityjson-schemas-2.0.2";
  ASSERT_EQ(std::system("command -v node >/dev/null 2>&1"), 0) << "node is not on PATH: scripts/setup.sh installs it (the validators run under it)";
  TempDir tmp;
  Scene a("A", kOffset, 0);
  Scene b("B", kOffset + Eigen::Vector3d(300, -200, -3), 0.25);
  const ordered_json one = cityjson_building(a.b);
  write(tmp.path / "a.city.json", one.dump(1));
  write(tmp.path / "a.expect.json", expectation(a, 1, 3).dump());
  EXPECT_EQ(run_checker(tmp.path / "a.city.json", tmp.path / "a.expect.json", tmp.path), 0);

  const ExportBuilding list[] = {a.b, b.b};
  write(tmp.path / "c.city.json", cityjson_complex(list, "complex").dump());
  ordered_json ce = expectation(b, 2, 6);
  write(tmp.path / "c.expect.json", ce.dump());
  EXPECT_EQ(run_checker(tmp.path / "c.city.json", tmp.path / "c.expect.json", tmp.path), 0);

  ordered_json bad_index = one;  // a reference point past the vertex list
  bad_index["CityObjects"]["A-d1"]["geometry"][0]["boundaries"][0] = one["vertices"].size();
  write(tmp.path / "bad_index.city.json", bad_index.dump());
  EXPECT_NE(run_checker(tmp.path / "bad_index.city.json", {}, tmp.path), 0);

  ordered_json bad_ring = one;  // a roof triangle corner past the vertex list
  bad_ring["CityObjects"]["A"]["geometry"][0]["boundaries"][0][0][1] = one["vertices"].size() + 5;
  write(tmp.path / "bad_ring.city.json", bad_ring.dump());
  EXPECT_NE(run_checker(tmp.path / "bad_ring.city.json", {}, tmp.path), 0);

  ordered_json bad_type = one;  // a schema violation
  bad_type["CityObjects"]["A"]["type"] = "Buildingx";
  write(tmp.path / "bad_type.city.json", bad_type.dump());
  EXPECT_NE(run_checker(tmp.path / "bad_type.city.json", {}, tmp.path), 0);

  ordered_json far = expectation(a, 1, 3);  // the expectation itself is checked
  far["instances"][0]["point"][0] = far["instances"][0]["point"][0].get<double>() + 0.01;
  write(tmp.path / "far.expect.json", far.dump());
  EXPECT_NE(run_checker(tmp.path / "a.city.json", tmp.path / "far.expect.json", tmp.path), 0);
}

}  // namespace
}  // namespace jishou
