// PLY reader/writer: the real Stanford scans, generated files of every format and scalar type,
// polygon and bad-index faces, and generated bad inputs (each a DataError naming the file).
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include <fmt/format.h>

#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "library/ply.hpp"
#include "tests/test_support.hpp"

namespace jishou {
namespace {
namespace fs = std::filesystem;
using test::TempDir;
using test::write_bytes;

// ---- a tiny independent PLY encoder for the tests ----

// Appends `v` as PLY scalar `type` (any spelling) in the given byte order.
void put(std::string& out, const std::string& type, double v, bool big_endian) {
  auto raw = [&](auto x) {
    char b[sizeof(x)];
    std::memcpy(b, &x, sizeof(x));
    if (big_endian == (std::endian::native == std::endian::little))
      for (std::size_t i = 0; i < sizeof(x) / 2; ++i) std::swap(b[i], b[sizeof(x) - 1 - i]);
    out.append(b, sizeof(x));
  };
  if (type == "char" || type == "int8") raw(std::int8_t(v));
  else if (type == "uchar" || type == "uint8") raw(std::uint8_t(v));
  else if (type == "short" || type == "int16") raw(std::int16_t(v));
  else if (type == "ushort" || type == "uint16") raw(std::uint16_t(v));
  else if (type == "int" || type == "int32") raw(std::int32_t(v));
  else if (type == "uint" || type == "uint32") raw(std::uint32_t(v));
  else if (type == "float" || type == "float32") raw(float(v));
  else if (type == "double" || type == "float64") raw(double(v));
  else ADD_FAILURE() << "bad type " << type;
}

// One value of a row: its PLY type and value; `list` marks a list property (count then items).
struct Col {
  std::string type;
  std::vector<double> values;  // one value for scalars; items for lists
  std::string count_type;      // non-empty for lists
};

std::string encode_row(const std::vector<Col>& row, const std::string& format) {
  std::string out;
  const bool ascii = format == "ascii", be = format == "binary_big_endian";
  for (const auto& c : row) {
    if (!c.count_type.empty()) {
      if (ascii) out += std::to_string(c.values.size()) + " ";
      else put(out, c.count_type, double(c.values.size()), be);
    }
    for (double v : c.values) {
      if (ascii) {
        char b[64];
        std::snprintf(b, sizeof b, "%.17g ", v);
        out += b;
      } else {
        put(out, c.type, v, be);
      }
    }
  }
  if (ascii) out += "\n";
  return out;
}

const std::vector<std::string> kTypes = {"char",  "uchar",  "short", "ushort", "int",   "uint",
                                         "float", "double", "int8",  "uint8",  "int16", "uint16",
                                         "int32", "uint32", "float32", "float64"};
const std::vector<std::string> kFormats = {"ascii", "binary_little_endian", "binary_big_endian"};

bool is_float_type(const std::string& t) { return t == "float" || t == "double" || t == "float32" || t == "float64"; }

// Writes `bytes` to a file, reads it and expects a DataError that names the file and contains `fragment`.
void expect_data_error(const std::string& bytes, const std::string& what, const std::string& fragment) {
  TempDir tmp;
  const fs::path file = tmp / "bad_input.ply";
  write_bytes(file, bytes);
  try {
    read_ply(file);
    ADD_FAILURE() << what << ": no error";
  } catch (const DataError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(file.string()), std::string::npos) << what << ": message does not name the file: " << msg;
    EXPECT_NE(msg.find(fragment), std::string::npos) << what << ": expected '" << fragment << "' in: " << msg;
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": wrong exception type: " << e.what();
  }
}

// ---- real data ----

struct ScanTruth {
  const char* file;
  std::size_t points;
  std::size_t grid;
  double lo[3], hi[3];
};
// Counts from each header; bounds computed independently with a plain python script over the
// ascii vertex rows. The reader parses ascii as double, so the bounds must match exactly.
const ScanTruth kScans[] = {
    {"bun000.ply", 40256, 204800, {-0.09475, 0.0357363, -0.0586982}, {0.061, 0.18794, 0.0587228}},
    {"bun045.ply", 40097, 204800, {-0.06325, 0.0342091, -0.0451653}, {0.084, 0.187639, 0.0935233}},
    {"bun090.ply", 30379, 204800, {-0.05925, 0.0350033, -0.0748457}, {0.062, 0.187934, 0.060868}},
    {"bun180.ply", 40251, 204800, {-0.0615, 0.0340917, -0.0339278}, {0.09475, 0.187605, 0.0611871}},
    {"bun270.ply", 31701, 204800, {-0.06225, 0.0347151, -0.0112586}, {0.059, 0.187623, 0.0942911}},
    {"bun315.ply", 35336, 204800, {-0.0735, 0.034122, -0.0194927}, {0.0735, 0.186932, 0.100634}},
    {"chin.ply", 37738, 204800, {-0.07125, 0.0340429, -0.0151589}, {0.1035, 0.166427, 0.144818}},
    {"ear_back.ply", 32193, 204800, {-0.084, 0.0257904, 0.00373257}, {0.1065, 0.187506, 0.115116}},
    {"top2.ply", 38298, 204800, {-0.0675, 0.0383489, -0.0133995}, {0.105, 0.166204, 0.128949}},
    {"top3.ply", 36023, 204800, {-0.104, 0.0354029, -0.0182449}, {0.089, 0.147251, 0.123772}},
};

TEST(PlyReal, StanfordRangeScans) {
  JISHOU_REQUIRE_SHARED(shared);
  for (const auto& t : kScans) {
    SCOPED_TRACE(t.file);
    const auto ply = read_ply(shared / "data/stanford-bunny-range-scans" / t.file);
    EXPECT_EQ(ply.format, "ascii");
    ASSERT_EQ(ply.positions.size(), t.points);
    EXPECT_EQ(ply.elements, (std::vector<std::string>{"vertex", "range_grid"}));
    EXPECT_EQ(ply.vertex_properties, (std::vector<std::string>{"x", "y", "z"}));
    EXPECT_EQ(ply.position_type, "float");
    EXPECT_TRUE(ply.normals.empty());
    EXPECT_TRUE(ply.faces.empty());
    Eigen::Vector3d lo = ply.positions[0], hi = ply.positions[0];
    for (const auto& p : ply.positions) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(lo[k], t.lo[k]) << "axis " << k;
      EXPECT_EQ(hi[k], t.hi[k]) << "axis " << k;
    }
  }
}

TEST(PlyReal, StanfordReferenceMeshAndNpmBunny) {
  JISHOU_REQUIRE_SHARED(shared);
  const auto ref = read_ply(shared / "data/stanford-bunny-range-scans/reference/bun_zipper_res3.ply");
  EXPECT_EQ(ref.positions.size(), 1889u);
  EXPECT_EQ(ref.faces.size(), 3851u);
  EXPECT_EQ(ref.faces_invalid, 0u);
  EXPECT_EQ(ref.vertex_properties, (std::vector<std::string>{"x", "y", "z", "confidence", "intensity"}));
  // First vertex row of the file: -0.0369122 0.127512 0.00276757 0.850855 0.5
  EXPECT_EQ(ref.positions[0], Eigen::Vector3d(-0.0369122, 0.127512, 0.00276757));
  const auto npm = read_ply(shared / "data/npm-bunny/bunny_npm.ply");
  EXPECT_EQ(npm.positions.size(), 1839u);
  EXPECT_EQ(npm.faces.size(), 3674u);
  EXPECT_EQ(npm.faces_invalid, 0u);
}

TEST(PlyReal, BinaryFilesWithNormals) {
  JISHOU_REQUIRE_SHARED(shared);
  const auto hippo = read_ply(shared / "data/cgal-scanned-figurines/hippo1.ply");
  EXPECT_EQ(hippo.format, "binary_little_endian");
  EXPECT_EQ(hippo.position_type, "double");
  ASSERT_EQ(hippo.positions.size(), 6104u);
  ASSERT_EQ(hippo.normals.size(), 6104u);
  // Unit normals stored as double, read into float: |n| = 1 within a few float ulps (the file's
  // own normalisation is unknown, so allow 1e-3).
  for (const auto& n : hippo.normals) ASSERT_NEAR(n.norm(), 1.0f, 1e-3f);
  const auto rs1 = read_ply(shared / "data/pcl-test-clouds/ply/rs1.ply");
  EXPECT_EQ(rs1.positions.size(), 289541u);
  const auto chef = read_ply(shared / "data/pcl-test-clouds/ply/chef.ply");
  EXPECT_EQ(chef.positions.size(), 5092u);
  EXPECT_EQ(chef.normals.size(), 5092u);
}

// ---- generated files of every variant ----

// A file with an extra element before and after the vertices, vertex properties of every type
// (a list among them), and faces with extra properties; returns the bytes.
std::string variant_file(const std::string& format, const std::string& xyz_type, const std::string& count_type,
                         const std::string& index_type, std::vector<Eigen::Vector3d>& positions) {
  const bool flt = is_float_type(xyz_type);
  positions = {{1, 2, 3}, {4, 5, 6}, {7, 8, 9}, {10, 11, 12}};
  if (flt)
    for (auto& p : positions) p = p * 0.5 + Eigen::Vector3d(-0.25, 0.125, -3.75);  // exact in float
  std::string h = "ply\nformat " + format + " 1.0\ncomment generated\nobj_info some info\n";
  h += "element material 2\nproperty uchar red\nproperty list uchar float weights\n";
  h += "element vertex 4\n";
  for (const auto& t : kTypes) h += "property " + t + " extra_" + t + "\n";
  h += "property " + xyz_type + " x\nproperty " + xyz_type + " y\n";
  h += "property list uint8 int16 vlist\n";
  h += "property " + xyz_type + " z\n";
  h += "element face 2\nproperty int flags\nproperty list " + count_type + " " + index_type +
       " vertex_indices\nproperty float quality\n";
  h += "element trailer 1\nproperty double t\n";
  h += "end_header\n";
  std::string body;
  body += encode_row({{"uchar", {200}, ""}, {"float", {0.5, 1.5}, "uchar"}}, format);
  body += encode_row({{"uchar", {7}, ""}, {"float", {}, "uchar"}}, format);
  for (const auto& p : positions) {
    std::vector<Col> row;
    for (const auto& t : kTypes) row.push_back({t, {is_float_type(t) ? -1.5 : 100}, ""});
    row.push_back({xyz_type, {p.x()}, ""});
    row.push_back({xyz_type, {p.y()}, ""});
    row.push_back({"int16", {-3, 4, 5}, "uint8"});
    row.push_back({xyz_type, {p.z()}, ""});
    body += encode_row(row, format);
  }
  body += encode_row({{"int", {-9}, ""}, {index_type, {0, 1, 2}, count_type}, {"float", {0.25}, ""}}, format);
  body += encode_row({{"int", {9}, ""}, {index_type, {3, 2, 1, 0}, count_type}, {"float", {0.75}, ""}}, format);
  body += encode_row({{"double", {1e300}, ""}}, format);
  return h + body;
}

TEST(PlyVariants, EveryFormatAndScalarType) {
  TempDir tmp;
  int files = 0;
  for (const auto& format : kFormats)
    for (const auto& t : kTypes) {
      // Count and index types cycle through the integer types so each appears in each format.
      static const std::vector<std::string> counts = {"uchar", "ushort", "uint", "char", "int16", "int32"};
      static const std::vector<std::string> indices = {"int", "uint", "ushort", "int32", "uint8", "short"};
      const std::string ct = counts[std::size_t(files) % counts.size()];
      const std::string it = indices[std::size_t(files) % indices.size()];
      SCOPED_TRACE(format + " " + t + " list " + ct + " " + it);
      std::vector<Eigen::Vector3d> expected;
      const fs::path file = tmp / fmt::format("v{}.ply", files++);
      write_bytes(file, variant_file(format, t, ct, it, expected));
      const auto ply = read_ply(file);
      EXPECT_EQ(ply.format, format);
      EXPECT_EQ(ply.elements, (std::vector<std::string>{"material", "vertex", "face", "trailer"}));
      ASSERT_EQ(ply.positions.size(), 4u);
      for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(ply.positions[i], expected[i]) << "vertex " << i;
      EXPECT_EQ(ply.vertex_properties.size(), kTypes.size() + 4);
      static const char* canonical[] = {"char", "uchar", "short", "ushort", "int", "uint", "float", "double"};
      const auto pos = std::find(kTypes.begin(), kTypes.end(), t) - kTypes.begin();
      EXPECT_EQ(ply.position_type, canonical[pos % 8]);
      ASSERT_EQ(ply.faces.size(), 3u);  // a triangle and a quad split in two
      EXPECT_EQ(ply.faces[0], (std::array<std::uint32_t, 3>{0, 1, 2}));
      EXPECT_EQ(ply.faces[1], (std::array<std::uint32_t, 3>{3, 2, 1}));
      EXPECT_EQ(ply.faces[2], (std::array<std::uint32_t, 3>{3, 1, 0}));
      EXPECT_EQ(ply.polygons_triangulated, 1u);
      EXPECT_EQ(ply.faces_invalid, 0u);
      EXPECT_TRUE(ply.normals.empty());
      // The float-local form holds the same points: offsets from the centre of the double bounds.
      const auto loc = read_ply_local_bytes(read_file(file), file.string());
      EXPECT_TRUE(loc.data.positions.empty());
      EXPECT_EQ(loc.finite, 4u);
      EXPECT_EQ(loc.bbox_min, expected[0]);
      EXPECT_EQ(loc.bbox_max, expected[3]);
      EXPECT_EQ(loc.origin, 0.5 * expected[0] + 0.5 * expected[3]);
      ASSERT_EQ(loc.local.size(), 4u);
      for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(loc.local[i], (expected[i] - loc.origin).cast<float>());
      EXPECT_EQ(loc.data.faces, ply.faces);
    }
}

TEST(PlyVariants, LocalFormKeepsNonFiniteRowsAndIgnoresThemForBounds) {
  for (const auto& format : kFormats) {
    SCOPED_TRACE(format);
    std::string f = "ply\nformat " + format +
                    " 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
                    "property float nx\nproperty float ny\nproperty float nz\nend_header\n";
    const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
    const double rows[4][3] = {{500000, 4400000, 50}, {nan, 0, 0}, {500010, 4400020, 52}, {0, -inf, 0}};
    for (const auto& r : rows)
      f += encode_row({{"double", {r[0]}, ""}, {"double", {r[1]}, ""}, {"double", {r[2]}, ""}, {"float", {0}, ""},
                       {"float", {0}, ""}, {"float", {1}, ""}},
                      format);
    const auto loc = read_ply_local_bytes(f, "local.ply");
    EXPECT_EQ(loc.finite, 2u);
    EXPECT_EQ(loc.origin, Eigen::Vector3d(500005, 4400010, 51));
    EXPECT_EQ(loc.bbox_min, Eigen::Vector3d(500000, 4400000, 50));
    ASSERT_EQ(loc.local.size(), 4u);
    EXPECT_EQ(loc.local[0], Eigen::Vector3f(-5, -10, -1));
    EXPECT_TRUE(std::isnan(loc.local[1].x()));
    EXPECT_TRUE(std::isinf(loc.local[3].y()));
    EXPECT_EQ(loc.data.normals.size(), 4u);
  }
}

TEST(PlyVariants, NormalsAndBigEndianDoublesKeepFullPrecision) {
  // Survey-size double coordinates survive big-endian decoding bit for bit.
  for (const auto& format : kFormats) {
    SCOPED_TRACE(format);
    std::string f = "ply\nformat " + format +
                    " 1.0\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\n"
                    "property float nx\nproperty float ny\nproperty float nz\nend_header\n";
    f += encode_row({{"double", {500000.123456789}, ""}, {"double", {4400000.987654321}, ""},
                     {"double", {50.0001}, ""}, {"float", {0}, ""}, {"float", {0.6}, ""}, {"float", {0.8}, ""}},
                    format);
    f += encode_row({{"double", {-1e-9}, ""}, {"double", {0}, ""}, {"double", {1e12}, ""},
                     {"float", {1}, ""}, {"float", {0}, ""}, {"float", {0}, ""}},
                    format);
    const auto ply = read_ply_bytes(f, "mem.ply");
    ASSERT_EQ(ply.positions.size(), 2u);
    EXPECT_EQ(ply.positions[0], Eigen::Vector3d(500000.123456789, 4400000.987654321, 50.0001));
    EXPECT_EQ(ply.positions[1], Eigen::Vector3d(-1e-9, 0, 1e12));
    ASSERT_EQ(ply.normals.size(), 2u);
    EXPECT_EQ(ply.normals[0], Eigen::Vector3f(0, 0.6f, 0.8f));
    EXPECT_EQ(ply.normals[1], Eigen::Vector3f(1, 0, 0));
  }
}

TEST(PlyVariants, PartialNormalsAreIgnoredAndCrlfHeaderIsAccepted) {
  const std::string f =
      "ply\r\nformat ascii 1.0\r\nelement vertex 1\r\nproperty float x\r\nproperty float y\r\n"
      "property float z\r\nproperty float nx\r\nend_header\r\n1 2 3 4\r\n";
  const auto ply = read_ply_bytes(f, "crlf.ply");
  ASSERT_EQ(ply.positions.size(), 1u);
  EXPECT_EQ(ply.positions[0], Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(ply.normals.empty());
}

TEST(PlyVariants, NonFiniteValuesAreKeptAsRead) {
  const std::string f =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "end_header\nnan 1 2\n1 inf 2\n1 2 -inf\n";
  const auto ply = read_ply_bytes(f, "nan.ply");
  ASSERT_EQ(ply.positions.size(), 3u);
  EXPECT_TRUE(std::isnan(ply.positions[0].x()));
  EXPECT_TRUE(std::isinf(ply.positions[1].y()));
  EXPECT_TRUE(std::isinf(ply.positions[2].z()) && ply.positions[2].z() < 0);
}

TEST(PlyFaces, PolygonsAreFannedAndBadFacesDroppedAndCounted) {
  const std::string f =
      "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 7\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.5 2 0\n"
      "3 0 1 2\n"        // triangle
      "5 0 1 2 4 3\n"    // pentagon: 3 triangles
      "3 0 1 5\n"        // index == vertex count: dropped
      "3 0 -1 2\n"       // negative: dropped
      "2 0 1\n"          // two corners: dropped
      "0\n"              // no corners: dropped
      "4 0 1 2 3\n";     // quad: 2 triangles
  const auto ply = read_ply_bytes(f, "faces.ply");
  EXPECT_EQ(ply.faces_invalid, 4u);
  EXPECT_EQ(ply.polygons_triangulated, 2u);
  const std::vector<std::array<std::uint32_t, 3>> expected = {{0, 1, 2}, {0, 1, 2}, {0, 2, 4}, {0, 4, 3},
                                                              {0, 1, 2}, {0, 2, 3}};
  EXPECT_EQ(ply.faces, expected);
}

// ---- writer ----

TEST(PlyWriter, RoundTripFloatAndDouble) {
  TempDir tmp;
  const std::vector<Eigen::Vector3d> pos = {{500000.1234, 4400000.5678, 50.25}, {-1.5, 2.25, 1e-3}, {0, 0, 0}};
  const std::vector<Eigen::Vector3f> nrm = {{0, 0, 1}, {0.6f, 0.8f, 0}, {1, 0, 0}};
  const std::vector<std::array<std::uint32_t, 3>> faces = {{0, 1, 2}, {2, 1, 0}};
  write_ply(tmp / "d.ply", pos, nrm, faces, {.double_positions = true, .comment = "two\nlines"});
  const auto d = read_ply(tmp / "d.ply");
  EXPECT_EQ(d.format, "binary_little_endian");
  EXPECT_EQ(d.position_type, "double");
  EXPECT_EQ(d.positions, pos);
  EXPECT_EQ(d.normals, nrm);
  EXPECT_EQ(d.faces, faces);
  write_ply(tmp / "f.ply", pos, {}, {});
  const auto f = read_ply(tmp / "f.ply");
  EXPECT_EQ(f.position_type, "float");
  EXPECT_TRUE(f.normals.empty());
  EXPECT_TRUE(f.faces.empty());
  EXPECT_EQ(f.elements, (std::vector<std::string>{"vertex"}));
  ASSERT_EQ(f.positions.size(), pos.size());
  for (std::size_t i = 0; i < pos.size(); ++i) EXPECT_EQ(f.positions[i], pos[i].cast<float>().cast<double>());
  write_ply(tmp / "empty.ply", {}, {}, {});
  EXPECT_TRUE(read_ply(tmp / "empty.ply").positions.empty());
}

TEST(PlyWriter, RejectsInconsistentInput) {
  TempDir tmp;
  EXPECT_THROW(write_ply(tmp / "a.ply", {{0, 0, 0}}, {{0, 0, 1}, {0, 0, 1}}, {}), UsageError);
  EXPECT_THROW(write_ply(tmp / "b.ply", {{0, 0, 0}}, {}, {{0, 0, 1}}), UsageError);
  EXPECT_FALSE(fs::exists(tmp / "a.ply"));
  EXPECT_FALSE(fs::exists(tmp / "b.ply"));
}

// ---- bad inputs ----

const std::string kXyz = "element vertex 2\nproperty float x\nproperty float y\nproperty float z\n";

TEST(PlyBad, HeaderProblems) {
  expect_data_error("", "empty", "empty");
  expect_data_error("PLY\n", "wrong magic", "not a PLY");
  expect_data_error("\x7f" "ELF\x02\x01\x01 garbage", "garbage", "not a PLY");
  expect_data_error("ply\nformat ascii 1.0\n" + kXyz, "missing end_header", "end_header");
  expect_data_error("ply\n" + kXyz + "end_header\n0 0 0\n0 0 0\n", "missing format", "format");
  expect_data_error("ply\nformat ascii 1.0\n" + kXyz + "colour red\nend_header\n", "bad keyword", "colour");
  expect_data_error("ply\nformat binary_middle_endian 1.0\n" + kXyz + "end_header\n", "bad format", "format");
  expect_data_error("ply\nformat ascii 2.0\n" + kXyz + "end_header\n", "bad version", "version");
  expect_data_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n", "bad type",
                    "type");
  expect_data_error("ply\nformat ascii 1.0\nproperty float x\nend_header\n", "property first", "before");
  expect_data_error("ply\nformat ascii 1.0\nelement vertex -3\nend_header\n", "negative count", "count");
  expect_data_error("ply\nformat ascii 1.0\nelement vertex 99999999999999999999999\nend_header\n",
                    "overflowing count", "count");
  expect_data_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty list float int x\nend_header\n",
                    "float list count", "integer");
  expect_data_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n",
                    "no z", "x, y or z");
  expect_data_error("ply\nformat ascii 1.0\nelement face 0\nend_header\n", "no vertex element", "vertex");
  expect_data_error("ply\nformat ascii 1.0\n" + kXyz + kXyz + "end_header\n", "two vertex elements", "two");
  expect_data_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\nproperty float y\n"
                    "property float z\nend_header\n1 1 2 3\n",
                    "x as list", "list");
}

TEST(PlyBad, BodyLies) {
  const std::string ah = "ply\nformat ascii 1.0\n" + kXyz + "end_header\n";
  const std::string bh = "ply\nformat binary_little_endian 1.0\n" + kXyz + "end_header\n";
  expect_data_error(ah + "1 2 3\n", "ascii count larger than data", "2 'vertex' rows");
  expect_data_error(ah + "1.0 2.0 3.0\n4.0 5.0", "ascii truncated row", "end of data");
  expect_data_error(ah + "1 2 3\n4 5 6\n7 8 9\n", "ascii extra rows", "continues");
  expect_data_error(ah + "1 2 3\n4 x 6\n", "ascii bad number", "bad number 'x'");
  expect_data_error(ah + "1 2 3\n4 1.5.5 6\n", "ascii malformed number", "bad number");
  expect_data_error(bh + std::string(12, '\0'), "binary count larger than data", "2 'vertex' rows");
  expect_data_error(bh + std::string(25, '\0'), "binary extra bytes", "continues");
  expect_data_error("ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
                    "property float y\nproperty float z\nend_header\n" + std::string(48, '\0'),
                    "huge count", "rows");
  // Lists: counts that run past the end, or absurd ones.
  const std::string fl = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                         "property float y\nproperty float z\nelement face 1\nproperty list uint int vertex_indices\n"
                         "end_header\n" + std::string(36, '\0');
  std::string absurd = fl;
  put(absurd, "uint", 4000000000.0, false);
  absurd += std::string(12, '\0');
  expect_data_error(absurd, "absurd list count", "list count 4000000000");
  std::string short_list = fl;
  put(short_list, "uint", 4, false);
  short_list += std::string(12, '\0');
  expect_data_error(short_list, "list count past the end", "exceeds");
  const std::string al = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                         "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                         "0 0 0\n1 0 0\n0 1 0\n";
  expect_data_error(al + "-3 0 1 2\n", "negative ascii list count", "bad list count");
  expect_data_error(al + "2.5 0 1 2\n", "fractional ascii list count", "bad list count");
  expect_data_error(al + "200 0 1 2\n", "ascii list count too large", "exceeds");
  // A skipped element with a truncated list still fails.
  expect_data_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                    "property float z\nelement grid 2\nproperty list uchar int idx\nend_header\n0 0 0\n1 5\n2 1",
                    "truncated skipped element", "grid");
}

TEST(PlyBad, MissingFileIsMissingInput) {
  TempDir tmp;
  try {
    read_ply(tmp / "nope.ply");
    ADD_FAILURE() << "no error";
  } catch (const MissingInput& e) {
    EXPECT_NE(std::string(e.what()).find("nope.ply"), std::string::npos);
  }
}

TEST(PlyBad, BytesApiNamesTheGivenName) {
  try {
    read_ply_bytes("ply\nformat ascii 1.0\n", "in-memory-name");
    ADD_FAILURE() << "no error";
  } catch (const DataError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("in-memory-name: ", 0), 0u) << e.what();
  }
}

TEST(PlyBad, EveryTruncationOfAValidFileFailsCleanly) {
  // Cutting a valid binary file at any byte gives a DataError (never a crash or a silent short read).
  std::vector<Eigen::Vector3d> unused;
  const std::string full = variant_file("binary_big_endian", "double", "uchar", "int", unused);
  ASSERT_NO_THROW(read_ply_bytes(full, "full.ply"));
  for (std::size_t n = 0; n < full.size(); ++n) EXPECT_THROW(read_ply_bytes(full.substr(0, n), "cut.ply"), DataError) << n;
}

}  // namespace
}  // namespace jishou
