// Mesh I/O: the real figurine/statue/bunny files (counts and bounds computed independently with
// a plain-python reader), generated files of every variant (STL ascii/binary, OFF family, OBJ,
// glTF/GLB), write → read round trips, and generated bad inputs for every format.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "library/mesh_io.hpp"
#include "tests/test_support.hpp"

namespace jishou {
namespace {
namespace fs = std::filesystem;
using test::TempDir;
using test::write_bytes;
using Tri = std::array<std::uint32_t, 3>;

// ---- helpers ----

// Runs `f`, expects exception E whose message contains `needle` (the file name) and `also`.
template <class E, class F>
void expect_error(F&& f, const std::string& needle, const std::string& also = "") {
  try {
    f();
    ADD_FAILURE() << "no exception; expected one naming " << needle;
  } catch (const E& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(needle), std::string::npos) << "message does not name the file: " << msg;
    if (!also.empty()) {
      EXPECT_NE(msg.find(also), std::string::npos) << "message lacks '" << also << "': " << msg;
    }
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
  }
}

// Writes `bytes` to dir/name and expects read_mesh to throw DataError naming that path.
void expect_bad_file(const TempDir& dir, const std::string& name, const std::string& bytes,
                     const std::string& also = "") {
  const fs::path p = dir / name;
  write_bytes(p, bytes);
  expect_error<DataError>([&] { read_mesh(p); }, p.string(), also);
}

Mesh read_text(const TempDir& dir, const std::string& name, const std::string& bytes, MeshFileInfo* info = nullptr) {
  const fs::path p = dir / name;
  write_bytes(p, bytes);
  return read_mesh(p, info);
}

void put_u32(std::string& s, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void put_u16(std::string& s, std::uint16_t v) {
  s.push_back(static_cast<char>(v & 0xFF));
  s.push_back(static_cast<char>(v >> 8));
}
void put_f32(std::string& s, float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, 4);
  put_u32(s, b);
}

// Binary STL: 80-byte header (starting with `header`), count, 50-byte records.
std::string binary_stl(const std::vector<std::array<float, 9>>& tris, const std::string& header = "binary") {
  std::string s = header;
  s.resize(80, ' ');
  put_u32(s, static_cast<std::uint32_t>(tris.size()));
  for (const auto& t : tris) {
    for (int k = 0; k < 3; ++k) put_f32(s, 0.0f);  // normal (ignored)
    for (const float v : t) put_f32(s, v);
    put_u16(s, 0);
  }
  return s;
}

std::string ascii_facet(const std::array<float, 9>& t) {
  return fmt::format(
      "  facet normal 0 0 1\n    outer loop\n      vertex {} {} {}\n      vertex {} {} {}\n      vertex {} {} {}\n"
      "    endloop\n  endfacet\n",
      t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], t[8]);
}

// GLB container around a JSON text and a BIN chunk (both padded here).
std::string make_glb(std::string json, std::string bin) {
  while (json.size() % 4) json.push_back(' ');
  while (bin.size() % 4) bin.push_back('\0');
  std::string s = "glTF";
  put_u32(s, 2);
  put_u32(s, static_cast<std::uint32_t>(12 + 8 + json.size() + (bin.empty() ? 0 : 8 + bin.size())));
  put_u32(s, static_cast<std::uint32_t>(json.size()));
  put_u32(s, 0x4E4F534Au);
  s += json;
  if (!bin.empty()) {
    put_u32(s, static_cast<std::uint32_t>(bin.size()));
    put_u32(s, 0x004E4942u);
    s += bin;
  }
  return s;
}

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const std::uint32_t v = (std::uint32_t(std::uint8_t(in[i])) << 16) | (std::uint32_t(std::uint8_t(in[i + 1])) << 8) |
                            std::uint8_t(in[i + 2]);
    for (int k = 3; k >= 0; --k) out.push_back(t[(v >> (6 * k)) & 63]);
  }
  if (i + 1 == in.size()) {
    const std::uint32_t v = std::uint32_t(std::uint8_t(in[i])) << 16;
    out += {t[(v >> 18) & 63], t[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const std::uint32_t v = (std::uint32_t(std::uint8_t(in[i])) << 16) | (std::uint32_t(std::uint8_t(in[i + 1])) << 8);
    out += {t[(v >> 18) & 63], t[(v >> 12) & 63], t[(v >> 6) & 63], '='};
  }
  return out;
}

// A one-primitive glTF JSON: positions at bufferView 0, indices (of `index_type`) at bufferView 1.
nlohmann::json gltf_doc(std::size_t nv, std::size_t ni, int index_type, std::size_t pos_bytes, std::size_t idx_bytes) {
  return {{"asset", {{"version", "2.0"}}},
          {"scene", 0},
          {"scenes", {{{"nodes", {0}}}}},
          {"nodes", {{{"mesh", 0}}}},
          {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}}}}}}},
          {"accessors",
           {{{"bufferView", 0}, {"componentType", 5126}, {"count", nv}, {"type", "VEC3"}},
            {{"bufferView", 1}, {"componentType", index_type}, {"count", ni}, {"type", "SCALAR"}}}},
          {"bufferViews",
           {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", pos_bytes}},
            {{"buffer", 0}, {"byteOffset", pos_bytes}, {"byteLength", idx_bytes}}}},
          {"buffers", {{{"byteLength", pos_bytes + idx_bytes}}}}};
}

// Unit square in z=0 as two triangles (4 vertices): the small mesh of many tests.
const std::vector<Eigen::Vector3f> kSquare = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
const std::vector<Tri> kSquareFaces = {{0, 1, 2}, {0, 2, 3}};

std::string square_bin(int index_type) {
  std::string bin;
  for (const auto& v : kSquare)
    for (int k = 0; k < 3; ++k) put_f32(bin, v[k]);
  for (const auto& f : kSquareFaces)
    for (const std::uint32_t i : f) {
      if (index_type == 5121) bin.push_back(static_cast<char>(i));
      else if (index_type == 5123) put_u16(bin, static_cast<std::uint16_t>(i));
      else put_u32(bin, i);
    }
  return bin;
}

std::size_t index_size(int type) { return type == 5121 ? 1 : type == 5123 ? 2 : 4; }

// ---- real files ----

struct RealFile {
  const char* path;  // under ../shared/data
  const char* format;
  std::size_t vertices, triangles;
  Eigen::Vector3d origin;
  Eigen::Vector3f lo, hi;
  double area;
};

// Values from an independent plain-python reader (float32 rounding via struct.pack, the same
// origin rule); vertex/triangle counts agree with each folder's README.
const RealFile kRealFiles[] = {
    {"cgal-scanned-figurines/ChineseDragon-10kv.off", "off", 10000, 19994, {-4, 4, -982},
     {-30.433307647705078f, -56.69711685180664f, -54.6307373046875f},
     {31.164600372314453f, 56.19108581542969f, 54.68756103515625f}, 31686.883130409224},
    {"cgal-scanned-figurines/armadillo.off", "off", 26002, 52000, {0, 0, 0},
     {-63.50040054321289f, -54.20180130004883f, -57.70429992675781f},
     {63.517601013183594f, 97.10759735107422f, 57.71870040893555f}, 38164.90359392373},
    {"cgal-scanned-figurines/bull.off", "off", 6200, 12396, {0, 0, 0},
     {-0.5f, -0.3405050039291382f, -0.40067601203918457f}, {0.5f, 0.3405050039291382f, 0.40067601203918457f},
     1.2689362620330755},
    {"cgal-scanned-figurines/lion-head.off", "off", 8356, 16674, {0, 0, 0},
     {-0.3711790144443512f, -0.47551199793815613f, -0.5f}, {0.3711790144443512f, 0.47551199793815613f, 0.5f},
     1.9258818112445626},
    {"cgal-scanned-figurines/mannequin-devil.off", "off", 12977, 25888, {0, 0, 0},
     {-12.51413631439209f, -16.73684310913086f, -20.0f}, {12.51413631439209f, 16.73684310913086f, 20.0f},
     3329.325843725703},
    {"odedstein-statues/demosthenes-low-res.obj", "obj", 8394, 16719, {0, 0, 0},
     {-0.747314989566803f, -0.4921570122241974f, -0.5806210041046143f},
     {1.0034600496292114f, 2.2014598846435547f, 0.9547749757766724f}, 11.597212042082598},
    {"odedstein-statues/lionstatue.obj", "obj", 31825, 63338, {0, 0, 0},
     {-0.5034729838371277f, -0.007898000068962574f, -1.6642600297927856f},
     {0.5377079844474792f, 1.7850619554519653f, 1.1364400386810303f}, 7.889799160960457},
    {"npm-bunny/bunny_npm.ply", "ply", 1839, 3674, {0, 0, 0},
     {-4.958475112915039f, -0.003148999996483326f, -3.729832887649536f},
     {4.948850154876709f, 9.65474796295166f, 3.810638904571533f}, 218.6892711733933},
};

TEST(MeshIoReal, CountsBoundsAndAreaMatchIndependentReader) {
  JISHOU_REQUIRE_SHARED(shared);
  for (const RealFile& rf : kRealFiles) {
    SCOPED_TRACE(rf.path);
    MeshFileInfo info;
    const Mesh m = read_mesh(shared / "data" / rf.path, &info);
    EXPECT_EQ(info.format, rf.format);
    EXPECT_EQ(m.vertices.size(), rf.vertices);
    EXPECT_EQ(info.triangles_read, rf.triangles);
    EXPECT_EQ(m.faces.size(), rf.triangles);  // none of these files has a degenerate triangle
    EXPECT_EQ(info.dropped_degenerate + info.dropped_nonfinite + info.dropped_bad_index, 0u);
    EXPECT_EQ(m.origin, rf.origin);
    // Both readers round the same decimal text to the nearest double, then to float: exact.
    const auto [lo, hi] = m.local_bounds();
    EXPECT_EQ(lo, rf.lo);
    EXPECT_EQ(hi, rf.hi);
    // Same float vertices; only the summation order of the double area may differ.
    EXPECT_NEAR(m.area(), rf.area, 1e-9 * rf.area);
  }
}

TEST(MeshIoReal, PointCloudPlyHasNoTrianglesIsDataError) {
  JISHOU_REQUIRE_SHARED(shared);
  const fs::path p = shared / "data/cgal-scanned-figurines/hippo1.ply";
  expect_error<DataError>([&] { read_mesh(p); }, p.string(), "no usable triangle");
}

TEST(MeshIoReal, OffAndObjFirstVertexAndFaceAsInText) {
  JISHOU_REQUIRE_SHARED(shared);
  // armadillo.off line 3 is "-52.9283 67.3194 -57.6314"; demosthenes line 1 "v 0.674649 1.315020 0.146354".
  const Mesh a = read_mesh(shared / "data/cgal-scanned-figurines/armadillo.off");
  EXPECT_EQ(a.vertices[0], Eigen::Vector3f(-52.9283f, 67.3194f, -57.6314f));
  const Mesh d = read_mesh(shared / "data/odedstein-statues/demosthenes-low-res.obj");
  EXPECT_EQ(d.vertices[0], Eigen::Vector3f(0.674649f, 1.315020f, 0.146354f));
  // The dragon has |z| > 1000: origin (-4, 4, -982) is subtracted in double, then the local
  // value is rounded to float: error at most half a float ulp of the local value.
  const Mesh c = read_mesh(shared / "data/cgal-scanned-figurines/ChineseDragon-10kv.off");
  EXPECT_NEAR(c.vertex(0).x(), 0.1096656099, 2.4e-7);    // local 4.11: half ulp 2.4e-7
  EXPECT_NEAR(c.vertex(0).y(), 35.3522682190, 9.6e-7);   // local 31.35: half ulp 9.5e-7
  EXPECT_NEAR(c.vertex(0).z(), -981.0717163086, 6e-8);   // local 0.93: half ulp 6e-8
}

// ---- STL ----

const std::array<float, 9> kT0 = {0, 0, 0, 1, 0, 0, 1, 1, 0};
const std::array<float, 9> kT1 = {0, 0, 0, 1, 1, 0, 0, 1, 0};

TEST(MeshIoStl, BinaryWeldsSharedCorners) {
  TempDir dir;
  MeshFileInfo info;
  const Mesh m = read_text(dir, "sq.stl", binary_stl({kT0, kT1}), &info);
  EXPECT_EQ(info.format, "stl-binary");
  EXPECT_EQ(info.triangles_read, 2u);
  ASSERT_EQ(m.vertices.size(), 4u);  // 6 corners, 4 distinct positions
  EXPECT_EQ(m.vertices, kSquare);
  EXPECT_EQ(m.faces, kSquareFaces);
}

TEST(MeshIoStl, BinaryStartingWithSolidIsBinary) {
  TempDir dir;
  MeshFileInfo info;
  const Mesh m = read_text(dir, "solid.stl", binary_stl({kT0, kT1}, "solid exported by some CAD tool"), &info);
  EXPECT_EQ(info.format, "stl-binary");
  EXPECT_EQ(m.faces, kSquareFaces);
}

TEST(MeshIoStl, AsciiMultipleSolidsCrLfAndWelding) {
  TempDir dir;
  std::string text = "solid first part\r\n" + ascii_facet(kT0) + "endsolid first part\r\nsolid second\n" +
                     ascii_facet(kT1) + "endsolid second\n";
  MeshFileInfo info;
  const Mesh m = read_text(dir, "a.STL", text, &info);  // extension in upper case
  EXPECT_EQ(info.format, "stl-ascii");
  EXPECT_EQ(m.vertices, kSquare);
  EXPECT_EQ(m.faces, kSquareFaces);

  // A facet with 4 vertices (some exporters write quads) is fan-split like the square above.
  MeshFileInfo qi;
  const Mesh q = read_text(dir, "quad.stl",
                           "solid q\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\n"
                           "vertex 0 1 0\nendloop\nendfacet\nendsolid q\n",
                           &qi);
  EXPECT_EQ(qi.triangles_read, 2u);
  EXPECT_EQ(q.vertices, kSquare);
  EXPECT_EQ(q.faces, kSquareFaces);
}

TEST(MeshIoStl, DegenerateAndNonFiniteCountedExactly) {
  TempDir dir;
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const std::vector<std::array<float, 9>> tris = {
      kT0,
      {0, 0, 0, 0, 0, 0, 1, 1, 0},          // two identical corners: welded, repeated index
      {0, 0, 0, 1, 1, 1, 2, 2, 2},          // collinear: zero cross product
      {nan, 0, 0, 1, 0, 0, 1, 1, 0},        // NaN corner
      {0, 0, 0, inf, 0, 0, 1, 1, 0},        // Inf corner
      kT1};
  MeshFileInfo info;
  const Mesh m = read_text(dir, "d.stl", binary_stl(tris), &info);
  EXPECT_EQ(info.triangles_read, 6u);
  EXPECT_EQ(info.dropped_degenerate, 2u);
  EXPECT_EQ(info.dropped_nonfinite, 2u);
  EXPECT_EQ(info.dropped_bad_index, 0u);
  EXPECT_EQ(m.faces.size(), 2u);
  for (const auto& v : m.vertices) EXPECT_TRUE(v.allFinite());  // non-finite vertices removed

  // The same in ascii, with "nan"/"inf" spelled out.
  const std::string text = "solid x\n" + ascii_facet(kT0) +
                           "facet normal 0 0 0 outer loop vertex nan 0 0 vertex 1 0 0 vertex 1 1 0 endloop endfacet\n"
                           "facet normal 0 0 0 outer loop vertex 0 0 0 vertex -inf 0 0 vertex 1 1 0 endloop endfacet\n"
                           "facet normal 0 0 0 outer loop vertex 5 5 5 vertex 5 5 5 vertex 1 1 0 endloop endfacet\n"
                           "endsolid x\n";
  MeshFileInfo ai;
  const Mesh am = read_text(dir, "d_ascii.stl", text, &ai);
  EXPECT_EQ(ai.triangles_read, 4u);
  EXPECT_EQ(ai.dropped_nonfinite, 2u);
  EXPECT_EQ(ai.dropped_degenerate, 1u);
  EXPECT_EQ(am.faces.size(), 1u);
}

TEST(MeshIoStl, BadInputsAreDataErrorsNamingTheFile) {
  TempDir dir;
  const std::string good = binary_stl({kT0, kT1});
  expect_bad_file(dir, "empty.stl", "", "empty");
  expect_bad_file(dir, "short.stl", "abc", "shorter than a binary STL header");
  expect_bad_file(dir, "trunc.stl", good.substr(0, good.size() - 7), "header says 2 triangles");
  std::string lie = good;
  lie[80] = 3;  // header claims 3 triangles, file holds 2
  expect_bad_file(dir, "lie.stl", lie, "header says 3 triangles");
  const std::string solid_bin = binary_stl({kT0, kT1}, "solid but binary");
  expect_bad_file(dir, "solid_trunc.stl", solid_bin.substr(0, solid_bin.size() - 1), "binary data after 'solid'");
  expect_bad_file(dir, "zero.stl", binary_stl({}), "no usable triangle");
  const float nan = std::numeric_limits<float>::quiet_NaN();
  expect_bad_file(dir, "allnan.stl", binary_stl({{nan, nan, nan, 1, 0, 0, 0, 1, 0}}), "1 with a non-finite corner");
  const std::string facet = ascii_facet(kT0);
  expect_bad_file(dir, "a_trunc.stl", "solid t\n" + facet.substr(0, facet.size() / 2), "truncated");
  expect_bad_file(dir, "a_noend.stl", "solid t\n" + facet, "without 'endsolid'");
  expect_bad_file(dir, "a_word.stl", "solid t\nfacet normal 0 0 1\n outer lop\n", "expected 'loop'");
  expect_bad_file(dir, "a_num.stl",
                  "solid t\nfacet normal 0 0 1 outer loop vertex 1.0x 0 0 vertex 1 0 0 vertex 0 1 0 endloop endfacet\nendsolid\n",
                  "line 2: expected a number, found '1.0x'");
  expect_bad_file(dir, "a_range.stl",
                  "solid t\nfacet normal 0 0 1 outer loop vertex 1e999 0 0 vertex 1 0 0 vertex 0 1 0 endloop endfacet\nendsolid\n",
                  "out of range");
  expect_bad_file(dir, "a_two.stl",
                  "solid t\nfacet normal 0 0 1 outer loop vertex 0 0 0 vertex 1 0 0 endloop endfacet\nendsolid\n",
                  "facet has 2 vertices");
  expect_bad_file(dir, "a_empty_solid.stl", "solid nothing\nendsolid nothing\n", "no usable triangle (0 read");
  expect_bad_file(dir, "a_junk.stl", "solid t\n" + facet + "endsolid t\nhello\n", "found 'hello'");
}

// ---- OFF ----

TEST(MeshIoOff, VariantsCommentsPolygonsAndColours) {
  TempDir dir;
  // Plain OFF, comments everywhere, counts on the header line, a quad and a pentagon.
  const std::string off =
      "# leading comment\nOFF 5 2 0 # counts here\n\n0 0 0\n1 0 0 # c\n1 1 0\n0 1 0\n0.5 1.5 0\n"
      "4 0 1 2 3\n5 0 1 2 4 3\n";
  MeshFileInfo info;
  const Mesh m = read_text(dir, "poly.off", off, &info);
  EXPECT_EQ(info.format, "off");
  EXPECT_EQ(info.triangles_read, 2u + 3u);  // quad → 2, pentagon → 3 (fan from corner 0)
  const std::vector<Tri> fan = {{0, 1, 2}, {0, 2, 3}, {0, 1, 2}, {0, 2, 4}, {0, 4, 3}};
  EXPECT_EQ(m.faces, fan);
  EXPECT_EQ(m.vertices.size(), 5u);

  // COFF (RGBA per vertex) with face colours; NOFF (normals); CNOFF; STOFF (texture coords).
  const std::string coff =
      "COFF\n4 2 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n1 1 0 0 0 255 255\n0 1 0 9 9 9 9\n"
      "3 0 1 2 0.5 0.5 0.5\n3 0 2 3 1 0 0\n";
  const std::string noff = "NOFF\n4 2 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n1 1 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n3 0 2 3\n";
  const std::string cnoff =
      "CNOFF\n4 2\n0 0 0 0 0 1 1 1 1 1\n1 0 0 0 0 1 1 1 1 1\n1 1 0 0 0 1 1 1 1 1\n0 1 0 0 0 1 1 1 1 1\n3 0 1 2\n3 0 2 3\n";
  const std::string stoff = "STOFF\n4 2 0\n0 0 0 0 0\n1 0 0 1 0\n1 1 0 1 1\n0 1 0 0 1\n3 0 1 2\n3 0 2 3\n";
  const std::string crlf = "OFF\r\n4 2 0\r\n0 0 0\r\n1 0 0\r\n1 1 0\r\n0 1 0\r\n3 0 1 2\r\n3 0 2 3";  // no final EOL
  for (const auto& [name, text] : std::vector<std::pair<std::string, std::string>>{
           {"c.off", coff}, {"n.off", noff}, {"cn.off", cnoff}, {"st.off", stoff}, {"crlf.off", crlf}}) {
    SCOPED_TRACE(name);
    const Mesh v = read_text(dir, name, text);
    EXPECT_EQ(v.vertices, kSquare);
    EXPECT_EQ(v.faces, kSquareFaces);
  }

  // 4OFF: homogeneous coordinates divided by w; nOFF with dimension 3; header split over lines.
  const Mesh h = read_text(dir, "h.off", "4OFF\n4 2 0\n0 0 0 2\n2 0 0 2\n4 4 0 4\n0 3 0 3\n3 0 1 2\n3 0 2 3\n");
  EXPECT_EQ(h.vertices, kSquare);
  const Mesh n = read_text(dir, "nd.off", "nOFF\n3\n4\n2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n");
  EXPECT_EQ(n.vertices, kSquare);
  EXPECT_EQ(n.faces, kSquareFaces);
}

TEST(MeshIoOff, SurveyCoordinatesKeepMillimetres) {
  TempDir dir;
  // A 10 m triangle pair at (500000, 4400000, 50): the origin (rounded box centre) is taken
  // off in double, so the float local coordinates (|x| <= 5 m, ulp 4.8e-7) keep far below 1 mm.
  const std::string off =
      "OFF\n4 2 0\n500000.1234 4400000.5678 50.001\n500010.1234 4400000.5678 50.002\n"
      "500010.1234 4400010.5678 50.003\n500000.1234 4400010.5678 50.004\n3 0 1 2\n3 0 2 3\n";
  const Mesh m = read_text(dir, "survey.off", off);
  EXPECT_EQ(m.origin, Eigen::Vector3d(500005, 4400006, 50));
  EXPECT_NEAR(m.vertex(0).x(), 500000.1234, 1e-6);
  EXPECT_NEAR(m.vertex(0).y(), 4400000.5678, 1e-6);
  EXPECT_NEAR(m.vertex(3).z(), 50.004, 1e-6);
  EXPECT_NEAR(m.area(), 100.0, 1e-4);
}

TEST(MeshIoOff, DroppedTrianglesCountedExactly) {
  TempDir dir;
  // Faces: good, index 7 (of 5), negative index, NaN corner, repeated index, collinear, good.
  const std::string off =
      "OFF\n5 7 0\n0 0 0\n1 0 0\n1 1 0\nnan 0 0\n2 2 0\n"
      "3 0 1 2\n3 0 1 7\n3 -1 1 2\n3 3 1 2\n3 1 1 2\n3 0 2 4\n3 2 1 0\n";
  MeshFileInfo info;
  const Mesh m = read_text(dir, "drop.off", off, &info);
  EXPECT_EQ(info.triangles_read, 7u);
  EXPECT_EQ(info.dropped_bad_index, 2u);
  EXPECT_EQ(info.dropped_nonfinite, 1u);
  EXPECT_EQ(info.dropped_degenerate, 2u);
  EXPECT_EQ(m.vertices.size(), 4u);  // the NaN vertex is removed, indices remapped
  const std::vector<Tri> kept = {{0, 1, 2}, {2, 1, 0}};
  EXPECT_EQ(m.faces, kept);
  EXPECT_EQ(m.vertices[3], Eigen::Vector3f(2, 2, 0));
}

TEST(MeshIoOff, BadInputsAreDataErrorsNamingTheFile) {
  TempDir dir;
  const std::string body = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n";
  expect_bad_file(dir, "empty.off", "", "empty");
  expect_bad_file(dir, "comments.off", "# only\n\n# comments\n", "no OFF header");
  expect_bad_file(dir, "noheader.off", "4 2 0\n" + body, "OFF header keyword expected");
  expect_bad_file(dir, "binary.off", "OFF BINARY\n", "binary OFF");
  expect_bad_file(dir, "nocounts.off", "OFF\n", "no vertex/face counts");
  expect_bad_file(dir, "negative.off", "OFF\n-4 2 0\n" + body, "negative count");
  expect_bad_file(dir, "huge.off", "OFF\n1000000000000 2 0\n" + body, "impossible in a file of");
  expect_bad_file(dir, "more_v.off", "OFF\n6 2 0\n" + body, "file ends after 0 of the 2 faces");  // face lines taken as vertices
  expect_bad_file(dir, "trunc_v.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n", "file ends after 2 of the 4 vertices");
  expect_bad_file(dir, "trunc_f.off", "OFF\n4 3 0\n" + body, "file ends after 2 of the 3 faces");
  expect_bad_file(dir, "fewer.off", "OFF\n4 1 0\n" + body, "unexpected data after the 4 vertices and 1 faces");
  expect_bad_file(dir, "short_v.off", "OFF\n4 2 0\n0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n", "line 3: vertex 0 has 2 values");
  expect_bad_file(dir, "text_v.off", "OFF\n4 2 0\n0 0 zero\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n", "found 'zero'");
  expect_bad_file(dir, "k2.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 1\n", "has 2 corners");
  expect_bad_file(dir, "k_lie.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2\n", "declares 4 corners");
  expect_bad_file(dir, "idx_float.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2.5\n", "vertex index");
  expect_bad_file(dir, "all_bad.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "1 with an index out of range");
  expect_bad_file(dir, "all_inf.off", "OFF\n3 1 0\ninf 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "1 with a non-finite corner");
  expect_bad_file(dir, "w0.off", "4OFF\n3 1 0\n0 0 0 0\n1 0 0 1\n0 1 0 1\n3 0 1 2\n", "non-finite");
  expect_bad_file(dir, "ndim.off", "nOFF\n4\n3 1 0\n", "dimension 4");
}

// ---- OBJ ----

TEST(MeshIoObj, QuadsRelativeIndicesSlashesAndGroups) {
  TempDir dir;
  const std::string obj =
      "# square and a lifted triangle\nmtllib missing.mtl\no square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
      "vt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1 4/1/1\n"
      "g lifted\nv 0 0 1\nv 1 0 1 0.5 0.5 0.5\nv 0 1 1\nusemtl none\nf -3 -2 -1\nf 5//1 6//1 7//1\n"
      "\tf  2/1 3/1 4/1 \r\n";
  MeshFileInfo info;
  const Mesh m = read_text(dir, "g.obj", obj, &info);
  EXPECT_EQ(info.format, "obj");
  EXPECT_EQ(info.triangles_read, 5u);
  ASSERT_EQ(m.vertices.size(), 7u);
  EXPECT_EQ(m.vertices[5], Eigen::Vector3f(1, 0, 1));  // vertex colour columns ignored
  const std::vector<Tri> faces = {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}, {4, 5, 6}, {1, 2, 3}};
  EXPECT_EQ(m.faces, faces);
}

TEST(MeshIoObj, TinyobjloaderTrapsAreCaught) {
  TempDir dir;
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  // tinyobjloader accepts "f -5 -6 -7" with 3 vertices (indices -2, -3, -4): all out of range.
  expect_bad_file(dir, "trap.obj", tri + "f -5 -6 -7\n", "1 with an index out of range");
  MeshFileInfo info;
  const Mesh m = read_text(dir, "trap_mixed.obj", tri + "f 1 2 3\nf -5 -6 -7\nf 1 2 4\nf 3 2 -4\n", &info);
  EXPECT_EQ(info.triangles_read, 4u);
  EXPECT_EQ(info.dropped_bad_index, 3u);
  EXPECT_EQ(m.faces.size(), 1u);
  // tinyobjloader reads "nan"/"inf" as 0; here they are non-finite and counted.
  MeshFileInfo ni;
  const Mesh n = read_text(dir, "nan.obj", tri + "v nan 0 0\nv 0 inf 0\nf 1 2 3\nf 4 2 3\nf 1 5 3\n", &ni);
  EXPECT_EQ(ni.dropped_nonfinite, 2u);
  EXPECT_EQ(n.vertices.size(), 3u);
  EXPECT_EQ(n.faces.size(), 1u);
  // A degenerate face (repeated corner) is counted too.
  MeshFileInfo di;
  read_text(dir, "deg.obj", tri + "f 1 2 3\nf 1 1 2\n", &di);
  EXPECT_EQ(di.dropped_degenerate, 1u);
}

TEST(MeshIoObj, BadInputsAreDataErrorsNamingTheFile) {
  TempDir dir;
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  expect_bad_file(dir, "empty.obj", "", "empty");
  expect_bad_file(dir, "comments.obj", "# nothing\n\n", "no usable triangle (0 read");
  expect_bad_file(dir, "points.obj", tri, "no usable triangle (0 read");
  expect_bad_file(dir, "range.obj", tri + "f 1 2 4\n", "1 with an index out of range");
  expect_bad_file(dir, "zero.obj", tri + "f 0 1 2\n", "line 4: bad face corner '0'");
  expect_bad_file(dir, "overflow.obj", tri + "f 1 2 4294967297\n", "bad face corner '4294967297'");
  expect_bad_file(dir, "text_f.obj", tri + "f 1 2 x\n", "bad face corner 'x'");
  expect_bad_file(dir, "comment_f.obj", tri + "f 1 2 3 # c\n", "bad face corner '#'");
  expect_bad_file(dir, "slashes.obj", tri + "f 1/1/1/1 2 3\n", "bad face corner");
  expect_bad_file(dir, "two.obj", tri + "f 1 2\n", "face has 2 corners");
  std::string big = tri + "f";
  for (int i = 0; i < 300; ++i) {  // appended piecewise: GCC 12 warns falsely on " " + string&&
    big += ' ';
    big += std::to_string(1 + i % 3);
  }
  expect_bad_file(dir, "big.obj", big + "\n", "face has 300 corners");
  expect_bad_file(dir, "short_v.obj", "v 1 2\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "line 1: vertex has 2 coordinates");
  expect_bad_file(dir, "text_v.obj", "v 1 2 x\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "found 'x'");
  expect_bad_file(dir, "range_v.obj", "v 1 2 1e400\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "out of range");
  expect_bad_file(dir, "nul.obj", tri + std::string("f 1 2 3\0\n", 9), "NUL");
  expect_bad_file(dir, "trailing.obj", tri + "f 1 2 3/\n", "OBJ parse error");
}

// ---- glTF / GLB ----

TEST(MeshIoGltf, GlbWith8And16And32BitIndices) {
  TempDir dir;
  for (const int type : {5121, 5123, 5125}) {
    SCOPED_TRACE(type);
    const std::size_t ib = 6 * index_size(type);
    const std::string glb = make_glb(gltf_doc(4, 6, type, 48, ib).dump(), square_bin(type));
    MeshFileInfo info;
    const Mesh m = read_text(dir, "sq.glb", glb, &info);
    EXPECT_EQ(info.format, "glb");
    EXPECT_EQ(info.triangles_read, 2u);
    EXPECT_EQ(m.vertices, kSquare);
    EXPECT_EQ(m.faces, kSquareFaces);
    EXPECT_EQ(m.origin, Eigen::Vector3d::Zero());
  }
}

TEST(MeshIoGltf, AsciiGltfDataUriNodeTransformsAndSkippedModes) {
  TempDir dir;
  const std::string bin = square_bin(5125);
  nlohmann::json doc = gltf_doc(4, 6, 5125, 48, 24);
  doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(bin);
  // Two instances of the mesh: node 0 (translation 10, 0, 0; scale 2) → child node 1 rotated 90°
  // about z; node 2 holds the mesh untransformed. A LINES primitive (mode 1) is skipped.
  doc["nodes"] = {{{"translation", {10, 0, 0}}, {"scale", {2, 2, 2}}, {"children", {1}}},
                  {{"rotation", {0, 0, std::sqrt(0.5), std::sqrt(0.5)}}, {"mesh", 0}},
                  {{"mesh", 0}}};
  doc["scenes"][0]["nodes"] = {0, 2};
  doc["meshes"][0]["primitives"].push_back({{"attributes", {{"POSITION", 0}}}, {"indices", 1}, {"mode", 1}});
  MeshFileInfo info;
  const Mesh m = read_text(dir, "t.gltf", doc.dump(), &info);
  EXPECT_EQ(info.format, "gltf");
  EXPECT_EQ(info.triangles_read, 4u);
  ASSERT_EQ(m.vertices.size(), 8u);
  // Instance 1: p' = (10,0,0) + 2 * Rz(90°) p, so (1,0,0) → (10,2,0), (1,1,0) → (8,2,0).
  // Tolerance: the quaternion sqrt(0.5) is rounded, so cos 90° comes out ~1e-16, not 0.
  EXPECT_NEAR((m.vertex(1) - Eigen::Vector3d(10, 2, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((m.vertex(2) - Eigen::Vector3d(8, 2, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((m.vertex(3) - Eigen::Vector3d(8, 0, 0)).norm(), 0.0, 1e-12);
  EXPECT_EQ(m.vertex(6), Eigen::Vector3d(1, 1, 0));  // instance 2 untransformed
  const std::vector<Tri> faces = {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}, {4, 6, 7}};
  EXPECT_EQ(m.faces, faces);
  EXPECT_NEAR(m.area(), 4.0 + 1.0, 1e-12);

  // An external .bin beside the .gltf is read by read_mesh(path), refused from memory.
  write_bytes(dir / "ext.bin", bin);
  doc = gltf_doc(4, 6, 5125, 48, 24);
  doc["buffers"][0]["uri"] = "ext.bin";
  const Mesh e = read_text(dir, "ext.gltf", doc.dump());
  EXPECT_EQ(e.faces, kSquareFaces);
  expect_error<DataError>([&] { read_mesh_bytes(doc.dump(), "mem.gltf", "gltf"); }, "mem.gltf", "glTF parse error");
}

TEST(MeshIoGltf, ColumnMajorMatrixTranslationBecomesOrigin) {
  TempDir dir;
  nlohmann::json doc = gltf_doc(4, 6, 5125, 48, 24);
  doc["nodes"][0]["matrix"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 500000.5, 4400000.25, 50, 1};
  const Mesh m = read_text(dir, "mat.glb", make_glb(doc.dump(), square_bin(5125)));
  EXPECT_EQ(m.origin, Eigen::Vector3d(500000.5, 4400000.25, 50));  // pure translation: kept as origin
  EXPECT_EQ(m.vertices, kSquare);
  // A rotating matrix (90° about z) is applied in double; the origin rule then applies.
  doc["nodes"][0]["matrix"] = {0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  const Mesh r = read_text(dir, "rot.glb", make_glb(doc.dump(), square_bin(5125)));
  EXPECT_EQ(r.origin, Eigen::Vector3d::Zero());
  EXPECT_EQ(r.vertices[1], Eigen::Vector3f(0, 1, 0));   // (1,0,0) → (0,1,0), exact for 0/1 entries
  EXPECT_EQ(r.vertices[2], Eigen::Vector3f(-1, 1, 0));  // (1,1,0) → (-1,1,0)
  doc["nodes"][0]["matrix"] = {1, 0, 0};
  expect_bad_file(dir, "badmat.glb", make_glb(doc.dump(), square_bin(5125)), "");
}

TEST(MeshIoGltf, NonFiniteAndBadIndicesCounted) {
  TempDir dir;
  std::string bin;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (const float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 1.f, 1.f, 0.f, nan, 0.f, 0.f}) put_f32(bin, v);
  for (const std::uint16_t i : {0, 1, 2, 0, 1, 3, 0, 1, 4, 0, 0, 2}) put_u16(bin, i);
  MeshFileInfo info;
  const Mesh m = read_text(dir, "c.glb", make_glb(gltf_doc(4, 12, 5123, 48, 24).dump(), bin), &info);
  EXPECT_EQ(info.triangles_read, 4u);
  EXPECT_EQ(info.dropped_nonfinite, 1u);
  EXPECT_EQ(info.dropped_bad_index, 1u);
  EXPECT_EQ(info.dropped_degenerate, 1u);
  EXPECT_EQ(m.faces.size(), 1u);
}

TEST(MeshIoGltf, BadInputsAreDataErrorsNamingTheFile) {
  TempDir dir;
  const std::string bin = square_bin(5125);
  const std::string json = gltf_doc(4, 6, 5125, 48, 24).dump();
  const std::string good = make_glb(json, bin);
  ASSERT_NO_THROW(read_text(dir, "good.glb", good));
  expect_bad_file(dir, "empty.glb", "", "empty");
  expect_bad_file(dir, "magic.glb", "gltF" + good.substr(4), "magic");
  expect_bad_file(dir, "short.glb", good.substr(0, 10), "shorter than its 20-byte header");
  expect_bad_file(dir, "trunc.glb", good.substr(0, good.size() - 4), "header says");
  std::string lie = good;
  lie[12] = static_cast<char>(0xF0);  // JSON chunk length far beyond the file
  lie[13] = static_cast<char>(0xFF);
  lie[14] = static_cast<char>(0xFF);
  lie[15] = static_cast<char>(0xFF);
  expect_bad_file(dir, "jsonlen.glb", lie, "JSON chunk");
  std::string binlie = good;
  const std::size_t bin_at = 20 + (good.size() - 20 - 8 - bin.size());
  binlie[bin_at] = 100;  // BIN chunk claims 100 bytes, 72 present
  expect_bad_file(dir, "binlen.glb", binlie, "BIN chunk");
  expect_bad_file(dir, "badjson.glb", make_glb("{\"asset\": {\"version\": \"2.0\"", bin), "glTF parse error");
  expect_bad_file(dir, "count_lie.glb", make_glb(gltf_doc(5, 6, 5125, 48, 24).dump(), bin), "exceeds its bufferView");
  expect_bad_file(dir, "view_lie.glb", make_glb(gltf_doc(4, 6, 5125, 48, 240).dump(), bin), "");
  expect_bad_file(dir, "mod3.glb", make_glb(gltf_doc(4, 5, 5125, 48, 24).dump(), bin), "not a multiple of 3");
  expect_bad_file(dir, "idx_range.glb",
                  make_glb(gltf_doc(2, 6, 5125, 24, 24).dump(), square_bin(5125).substr(24)),
                  "with an index out of range");
  nlohmann::json d = gltf_doc(4, 6, 5125, 48, 24);
  d["meshes"][0]["primitives"][0]["attributes"] = {{"NORMAL", 0}};
  expect_bad_file(dir, "nopos.glb", make_glb(d.dump(), bin), "no POSITION");
  d = gltf_doc(4, 6, 5125, 48, 24);
  d["meshes"][0]["primitives"][0]["indices"] = 7;
  expect_bad_file(dir, "acc7.glb", make_glb(d.dump(), bin), "accessor");  // tinygltf checks this one itself
  d = gltf_doc(4, 6, 5125, 48, 24);
  d["accessors"][1]["componentType"] = 5126;
  expect_bad_file(dir, "floatidx.glb", make_glb(d.dump(), bin), "not unsigned");
  d = gltf_doc(4, 6, 5125, 48, 24);
  d["nodes"] = {{{"mesh", 0}, {"children", {1}}}, {{"children", {0}}}};
  expect_bad_file(dir, "cycle.glb", make_glb(d.dump(), bin), "reached twice");
  d = gltf_doc(4, 6, 5125, 48, 24);
  d["extensionsUsed"] = {"KHR_draco_mesh_compression"};
  d["extensionsRequired"] = {"KHR_draco_mesh_compression"};
  expect_bad_file(dir, "draco.glb", make_glb(d.dump(), bin), "unsupported extensions");
  d = gltf_doc(4, 6, 5125, 48, 24);
  d["buffers"][0]["byteLength"] = 0;  // makes tinygltf 2.7 throw std::out_of_range
  expect_bad_file(dir, "buf0.glb", make_glb(d.dump(), bin), "glTF parse error");
  d = gltf_doc(4, 6, 5125, 48, 24);
  d["accessors"][0]["byteOffset"] = 40;  // 4 positions from byte 40 run past the 48-byte view
  expect_bad_file(dir, "accoff.glb", make_glb(d.dump(), bin), "exceeds its bufferView");
  d = gltf_doc(4, 6, 5125, 48, 24);
  d["bufferViews"][0]["byteStride"] = 8;  // stride below the 12-byte element
  expect_bad_file(dir, "stride.glb", make_glb(d.dump(), bin), "stride 8 is smaller than an element");
  d = gltf_doc(4, 6, 5125, 48, 24);
  d["meshes"][0]["primitives"][0]["mode"] = 0;
  expect_bad_file(dir, "points.glb", make_glb(d.dump(), bin), "no triangle primitive");
}

// ---- writers and round trips ----

Mesh sample_mesh(const Eigen::Vector3d& origin) {
  Mesh m;
  m.origin = origin;
  m.vertices = {{0.1f, 0.2f, 0.3f}, {1.7f, -0.25f, 0.5f}, {0.33f, 2.1f, -1.0f}, {-3.3f, 0.0f, 0.125f}};
  m.faces = {{0, 1, 2}, {0, 2, 3}, {1, 3, 2}};
  return m;
}

TEST(MeshIoWrite, GlbIsValidGltfReadBackByTinygltf) {
  const Mesh m = sample_mesh({500000.25, 4400000.5, 50.125});
  const std::string glb = write_glb_bytes(m);
  ASSERT_EQ(glb.size() % 4, 0u);
  ASSERT_EQ(glb.compare(0, 4, "glTF"), 0);
  std::uint32_t json_len;
  std::memcpy(&json_len, glb.data() + 12, 4);
  EXPECT_EQ(json_len % 4, 0u);  // chunks 4-byte aligned

  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(glb.data()),
                                          static_cast<unsigned int>(glb.size())))
      << err;
  ASSERT_EQ(model.meshes.size(), 1u);
  ASSERT_EQ(model.nodes.size(), 1u);
  EXPECT_EQ(model.nodes[0].translation, (std::vector<double>{500000.25, 4400000.5, 50.125}));
  const tinygltf::Primitive& prim = model.meshes[0].primitives.at(0);
  EXPECT_EQ(prim.mode, TINYGLTF_MODE_TRIANGLES);
  const tinygltf::Accessor& pos = model.accessors.at(static_cast<std::size_t>(prim.attributes.at("POSITION")));
  const tinygltf::Accessor& idx = model.accessors.at(static_cast<std::size_t>(prim.indices));
  EXPECT_EQ(pos.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
  EXPECT_EQ(pos.count, 4u);
  EXPECT_EQ(pos.minValues, (std::vector<double>{-3.3f, -0.25f, -1.0f}));
  EXPECT_EQ(pos.maxValues, (std::vector<double>{1.7f, 2.1f, 0.5f}));
  EXPECT_EQ(idx.componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
  EXPECT_EQ(idx.count, 9u);
  // Positions through tinygltf's own buffer view.
  const tinygltf::BufferView& bv = model.bufferViews.at(static_cast<std::size_t>(pos.bufferView));
  float x3;
  std::memcpy(&x3, model.buffers.at(0).data.data() + bv.byteOffset + pos.byteOffset + 36, 4);
  EXPECT_EQ(x3, -3.3f);

  const Mesh zero = sample_mesh(Eigen::Vector3d::Zero());
  tinygltf::Model m0;
  const std::string glb0 = write_glb_bytes(zero);
  ASSERT_TRUE(loader.LoadBinaryFromMemory(&m0, &err, &warn, reinterpret_cast<const unsigned char*>(glb0.data()),
                                          static_cast<unsigned int>(glb0.size())));
  EXPECT_TRUE(m0.nodes.at(0).translation.empty());  // zero origin: no translation written
}

TEST(MeshIoWrite, GlbRoundTripIsExactIncludingOrigin) {
  TempDir dir;
  for (const Eigen::Vector3d& origin : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(500000.25, 4400000.5, 50.125)}) {
    const Mesh m = sample_mesh(origin);
    write_mesh(dir / "out.glb", m);
    MeshFileInfo info;
    const Mesh r = read_mesh(dir / "out.glb", &info);
    EXPECT_EQ(info.format, "glb");
    EXPECT_EQ(r.origin, m.origin);  // the node translation becomes the origin again
    EXPECT_EQ(r.vertices, m.vertices);
    EXPECT_EQ(r.faces, m.faces);
    EXPECT_EQ(read_mesh_bytes(write_glb_bytes(m), "mem", "glb").vertices, m.vertices);
  }
}

TEST(MeshIoWrite, PlyRoundTrip) {
  TempDir dir;
  // Origin zero: float positions written and read back bit for bit.
  const Mesh m = sample_mesh(Eigen::Vector3d::Zero());
  write_mesh(dir / "out.ply", m);
  MeshFileInfo info;
  const Mesh r = read_mesh(dir / "out.ply", &info);
  EXPECT_EQ(info.format, "ply");
  EXPECT_EQ(r.vertices, m.vertices);
  EXPECT_EQ(r.faces, m.faces);
  EXPECT_EQ(r.origin, m.origin);

  // Survey origin: folded into double positions. The reader picks the rounded box centre as
  // origin, so local floats differ; full coordinates agree to float rounding of |local| < 4 m
  // (half ulp 2.4e-7 m).
  const Mesh s = sample_mesh({500000.25, 4400000.5, 50.125});
  write_mesh(dir / "survey.ply", s);
  const Mesh rs = read_mesh(dir / "survey.ply");
  ASSERT_EQ(rs.vertices.size(), s.vertices.size());
  EXPECT_EQ(rs.faces, s.faces);
  for (std::size_t i = 0; i < s.vertices.size(); ++i) EXPECT_NEAR((rs.vertex(i) - s.vertex(i)).norm(), 0.0, 5e-7);
}

TEST(MeshIoWrite, RealFileRoundTripsThroughPlyAndGlb) {
  JISHOU_REQUIRE_SHARED(shared);
  TempDir dir;
  const Mesh m = read_mesh(shared / "data/cgal-scanned-figurines/ChineseDragon-10kv.off");
  for (const char* name : {"dragon.glb", "dragon.ply"}) {
    SCOPED_TRACE(name);
    write_mesh(dir / name, m);
    const Mesh r = read_mesh(dir / name);
    // GLB keeps origin + floats exactly; PLY writes origin + float in double, and the reader
    // recomputes the same origin from the same box, so both are exact.
    EXPECT_EQ(r.origin, m.origin);
    EXPECT_EQ(r.vertices, m.vertices);
    EXPECT_EQ(r.faces, m.faces);
  }
}

TEST(MeshIoWrite, RefusesUnwritableMeshes) {
  TempDir dir;
  const Mesh good = sample_mesh(Eigen::Vector3d::Zero());
  expect_error<UsageError>([&] { write_mesh(dir / "x.stl", good); }, (dir / "x.stl").string(), "expected .ply or .glb");
  expect_error<UsageError>([&] { write_mesh(dir / "e.glb", Mesh{}); }, (dir / "e.glb").string(), "without triangles");
  Mesh bad = good;
  bad.faces.push_back({0, 1, 4});
  expect_error<UsageError>([&] { write_mesh(dir / "b.ply", bad); }, (dir / "b.ply").string(), "vertex index 4");
  Mesh nan = good;
  nan.vertices[2].y() = std::numeric_limits<float>::quiet_NaN();
  expect_error<UsageError>([&] { write_mesh(dir / "n.glb", nan); }, (dir / "n.glb").string(), "vertex 2 is not finite");
  expect_error<UsageError>([&] { write_glb_bytes(nan); }, "GLB output", "not finite");
  EXPECT_FALSE(fs::exists(dir / "b.ply"));
  EXPECT_FALSE(fs::exists(dir / "n.glb"));
}

// ---- dispatch ----

TEST(MeshIoDispatch, MissingFileUnknownFormatAndBytes) {
  TempDir dir;
  const fs::path missing = dir / "none.obj";
  expect_error<MissingInput>([&] { read_mesh(missing); }, missing.string());
  write_bytes(dir / "m.xyz", "1 2 3\n");
  expect_error<UsageError>([&] { read_mesh(dir / "m.xyz"); }, (dir / "m.xyz").string(), "'.xyz'");
  expect_error<UsageError>([&] { read_mesh_bytes("x", "blob", "dxf"); }, "blob", "'dxf'");
  // read_mesh_bytes: each text format from memory, the name in errors.
  const Mesh s = read_mesh_bytes(binary_stl({kT0, kT1}), "mem.stl", "STL");
  EXPECT_EQ(s.faces, kSquareFaces);
  const Mesh o = read_mesh_bytes("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "mem.off", "off");
  EXPECT_EQ(o.faces.size(), 1u);
  expect_error<DataError>([&] { read_mesh_bytes("v 0 0 0\nf 1 1 1\n", "mem.obj", "obj"); }, "mem.obj", "1 degenerate");
  // PLY through read_ply: a binary file cut short is read_ply's DataError, naming the file.
  const Mesh sq = sample_mesh(Eigen::Vector3d::Zero());
  write_mesh(dir / "p.ply", sq);
  const std::string ply = read_file(dir / "p.ply");
  expect_bad_file(dir, "cut.ply", ply.substr(0, ply.size() - 5));
}

}  // namespace
}  // namespace jishou
