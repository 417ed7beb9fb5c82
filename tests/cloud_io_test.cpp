// Cloud I/O: real PLY/PCD/LAS files from ../shared, generated files of every format variant,
// survey-size offsets, the PLY writer's precision choice, bad inputs, and `jishou cloud info`.
#include <gtest/gtest.h>
#include <fmt/format.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>

#include "engine/cloud_io.hpp"
#include "engine/cloud_io_detail.hpp"
#include "library/error.hpp"
#include "library/ply.hpp"
#include "library/random.hpp"
#include "tests/test_support.hpp"

namespace jishou {
namespace {
namespace fs = std::filesystem;
using test::TempDir;
using test::write_bytes;

template <typename T>
void append(std::string& s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));  // the test machines are little-endian, as LAS and PCD binary are
  s.append(b, sizeof(T));
}
template <typename T>
void poke(std::string& s, std::size_t at, T v) {
  std::memcpy(s.data() + at, &v, sizeof(T));
}

// Expects read_cloud(file) to throw E with a message naming the file and containing `fragment`.
template <class E = DataError>
void expect_error(const fs::path& file, const std::string& fragment) {
  try {
    read_cloud(file);
    ADD_FAILURE() << file << ": no error";
  } catch (const E& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(file.string()), std::string::npos) << "message does not name the file: " << msg;
    EXPECT_NE(msg.find(fragment), std::string::npos) << "expected '" << fragment << "' in: " << msg;
  } catch (const std::exception& e) {
    ADD_FAILURE() << file << ": wrong exception type: " << e.what();
  }
}
void expect_bad_file(const TempDir& tmp, const std::string& filename, const std::string& bytes,
                     const std::string& fragment) {
  SCOPED_TRACE(filename + ": " + fragment);
  write_bytes(tmp / filename, bytes);
  expect_error(tmp / filename, fragment);
}

// ---- real data ----

struct ScanTruth {
  const char* file;
  std::size_t points;
  double lo[3], hi[3];
};
// Header counts; bounds computed with a plain python script over the ascii vertex rows.
const ScanTruth kScans[] = {
    {"bun000.ply", 40256, {-0.09475, 0.0357363, -0.0586982}, {0.061, 0.18794, 0.0587228}},
    {"bun045.ply", 40097, {-0.06325, 0.0342091, -0.0451653}, {0.084, 0.187639, 0.0935233}},
    {"bun090.ply", 30379, {-0.05925, 0.0350033, -0.0748457}, {0.062, 0.187934, 0.060868}},
    {"bun180.ply", 40251, {-0.0615, 0.0340917, -0.0339278}, {0.09475, 0.187605, 0.0611871}},
    {"bun270.ply", 31701, {-0.06225, 0.0347151, -0.0112586}, {0.059, 0.187623, 0.0942911}},
    {"bun315.ply", 35336, {-0.0735, 0.034122, -0.0194927}, {0.0735, 0.186932, 0.100634}},
    {"chin.ply", 37738, {-0.07125, 0.0340429, -0.0151589}, {0.1035, 0.166427, 0.144818}},
    {"ear_back.ply", 32193, {-0.084, 0.0257904, 0.00373257}, {0.1065, 0.187506, 0.115116}},
    {"top2.ply", 38298, {-0.0675, 0.0383489, -0.0133995}, {0.105, 0.166204, 0.128949}},
    {"top3.ply", 36023, {-0.104, 0.0354029, -0.0182449}, {0.089, 0.147251, 0.123772}},
};

TEST(CloudReal, StanfordScansThroughReadCloud) {
  JISHOU_REQUIRE_SHARED(shared);
  for (const auto& t : kScans) {
    SCOPED_TRACE(t.file);
    CloudFileInfo info;
    const Cloud c = read_cloud(shared / "data/stanford-bunny-range-scans" / t.file, &info);
    EXPECT_EQ(info.format, "ply");
    EXPECT_EQ(info.points, t.points);
    EXPECT_EQ(c.size(), t.points);
    EXPECT_EQ(info.dropped_nonfinite, 0u);
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(info.bbox_min[k], t.lo[k]);
      EXPECT_EQ(info.bbox_max[k], t.hi[k]);
      EXPECT_EQ(c.origin[k], 0.5 * (t.lo[k] + t.hi[k]));
    }
    // Float local coordinates within 0.1 m of the origin: error <= half an ulp, 3.7e-9 m.
    const auto [lo, hi] = c.bounds();
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(lo[k], t.lo[k], 1e-8);
      EXPECT_NEAR(hi[k], t.hi[k], 1e-8);
    }
  }
}

TEST(CloudReal, PclAsciiPcd) {
  JISHOU_REQUIRE_SHARED(shared);
  const fs::path dir = shared / "data/pcl-test-clouds";
  CloudFileInfo info;
  const Cloud bun0 = read_cloud(dir / "bun0.pcd", &info);
  EXPECT_EQ(info.format, "pcd");
  ASSERT_EQ(bun0.size(), 397u);
  ASSERT_EQ(bun0.normals.size(), 397u);
  EXPECT_EQ(info.properties,
            (std::vector<std::string>{"x", "y", "z", "normal_x", "normal_y", "normal_z", "curvature"}));
  // First and last data lines of the file; local coordinates < 0.2 m, so float error < 1e-8 m.
  const Eigen::Vector3d first(0.0054215998, 0.11349, 0.040748999), last(-0.077930003, 0.17516001, -0.044399999);
  EXPECT_LT((bun0.point(0) - first).norm(), 1e-8);
  EXPECT_LT((bun0.point(396) - last).norm(), 1e-8);
  EXPECT_EQ(bun0.normals[0], Eigen::Vector3f(-0.16884723f, -0.45159745f, -0.87609947f));
  const std::pair<const char*, std::size_t> counts[] = {
      {"bun01.pcd", 200}, {"bun02.pcd", 217}, {"bun03.pcd", 197}, {"bun4.pcd", 361}, {"bunny.pcd", 397}};
  for (const auto& [file, n] : counts) EXPECT_EQ(read_cloud(dir / file).size(), n) << file;
}

TEST(CloudReal, PclCompressedPcdMatchesIndependentPlyConversions) {
  JISHOU_REQUIRE_SHARED(shared);
  const fs::path dir = shared / "data/pcl-test-clouds";
  const std::pair<const char*, std::size_t> files[] = {{"milk", 13704}, {"chef", 5092}, {"rs1", 289541}};
  for (const auto& [stem, n] : files) {
    SCOPED_TRACE(stem);
    CloudFileInfo info;
    const Cloud pcd = read_cloud(dir / (std::string(stem) + ".pcd"), &info);
    const Cloud ply = read_cloud(dir / "ply" / (std::string(stem) + ".ply"));
    EXPECT_EQ(info.coord_type, "float");
    ASSERT_EQ(pcd.size(), n);
    ASSERT_EQ(ply.size(), n);
    // Same float32 values in both files, so the same origin and bit-identical local points.
    EXPECT_EQ(pcd.origin, ply.origin);
    EXPECT_EQ(pcd.points, ply.points);
    EXPECT_EQ(pcd.normals, ply.normals);
  }
}

TEST(CloudReal, LasSample) {
  JISHOU_REQUIRE_SHARED(shared);
  CloudFileInfo info;
  const Cloud las = read_cloud(shared / "data/las-samples/simple.las", &info);
  EXPECT_EQ(info.format, "las");
  ASSERT_EQ(las.size(), 1065u);
  EXPECT_EQ(info.properties.back(), "blue");  // point format 3: gps_time then RGB
  // Header min/max (offsets 179-226), and the same from a python scan of the raw integers:
  // X 63561985..63898255, Y 84889970..85353543, Z 40659..58638 (scale 0.01, offset 0).
  const Eigen::Vector3d hdr_min(635619.85, 848899.70, 406.59), hdr_max(638982.55, 853535.43, 586.38);
  const Eigen::Vector3d raw_min(63561985 * 0.01, 84889970 * 0.01, 40659 * 0.01);
  const Eigen::Vector3d raw_max(63898255 * 0.01, 85353543 * 0.01, 58638 * 0.01);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(info.bbox_min[k], hdr_min[k], 0.005);  // within half the scale
    EXPECT_NEAR(info.bbox_max[k], hdr_max[k], 0.005);
    EXPECT_EQ(info.bbox_min[k], raw_min[k]);
    EXPECT_EQ(info.bbox_max[k], raw_max[k]);
  }
  // First and last records: (63701224, 84902831, 43166) and (63734285, 85324032, 42392).
  // Local coordinates up to 2318 m: float32 half-ulp 1.2e-4 m.
  EXPECT_LT((las.point(0) - Eigen::Vector3d(637012.24, 849028.31, 431.66)).cwiseAbs().maxCoeff(), 1.3e-4);
  EXPECT_LT((las.point(1064) - Eigen::Vector3d(637342.85, 853240.32, 423.92)).cwiseAbs().maxCoeff(), 1.3e-4);
}

// ---- PCD variants ----

// LZF stream made of literal runs only (valid liblzf output for incompressible data).
std::string lzf_literals(const std::string& data) {
  std::string out;
  for (std::size_t i = 0; i < data.size(); i += 32) {
    const std::size_t n = std::min<std::size_t>(32, data.size() - i);
    out.push_back(char(n - 1));
    out.append(data, i, n);
  }
  return out;
}

struct PcdField {
  std::string name;
  char type;
  int size;
  int count;
};

void put_value(std::string& s, const PcdField& f, double v) {
  if (f.type == 'F') f.size == 4 ? append(s, float(v)) : append(s, v);
  else if (f.type == 'I') {
    if (f.size == 1) append(s, std::int8_t(v));
    else if (f.size == 2) append(s, std::int16_t(v));
    else if (f.size == 4) append(s, std::int32_t(v));
    else append(s, std::int64_t(v));
  } else {
    if (f.size == 1) append(s, std::uint8_t(v));
    else if (f.size == 2) append(s, std::uint16_t(v));
    else if (f.size == 4) append(s, std::uint32_t(v));
    else append(s, std::uint64_t(v));
  }
}

// A PCD file; value(point, field, item) gives each value.
std::string make_pcd(const std::vector<PcdField>& fields, std::size_t width, std::size_t height, const std::string& data,
                     const std::function<double(std::size_t, std::size_t, int)>& value) {
  std::string h = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS";
  std::string sz = "SIZE", ty = "TYPE", ct = "COUNT";
  for (const auto& f : fields) {
    h += " " + f.name;
    sz += fmt::format(" {}", f.size);
    ty += fmt::format(" {}", f.type);
    ct += fmt::format(" {}", f.count);
  }
  const std::size_t n = width * height;
  h += "\n" + sz + "\n" + ty + "\n" + ct + fmt::format("\nWIDTH {}\nHEIGHT {}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {}\nDATA {}\n",
                                                         width, height, n, data);
  std::string body;
  if (data == "ascii") {
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t f = 0; f < fields.size(); ++f)
        for (int c = 0; c < fields[f].count; ++c) body += fmt::format("{} ", value(i, f, c));
      body += "\n";
    }
  } else if (data == "binary") {
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t f = 0; f < fields.size(); ++f)
        for (int c = 0; c < fields[f].count; ++c) put_value(body, fields[f], value(i, f, c));
  } else {
    std::string soa;
    for (std::size_t f = 0; f < fields.size(); ++f)
      for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < fields[f].count; ++c) put_value(soa, fields[f], value(i, f, c));
    const std::string z = lzf_literals(soa);
    append(body, std::uint32_t(z.size()));
    append(body, std::uint32_t(soa.size()));
    body += z;
    body += std::string(17, '\0');  // PCL pads compressed files; trailing bytes are allowed
  }
  return h + body;
}

TEST(CloudPcd, EveryDataKindAndFieldType) {
  TempDir tmp;
  const std::vector<std::pair<char, int>> xyz_types = {{'F', 4}, {'F', 8}, {'I', 1}, {'I', 2}, {'I', 4},
                                                        {'I', 8}, {'U', 1}, {'U', 2}, {'U', 4}, {'U', 8}};
  int file_no = 0;
  for (const std::string data : {"ascii", "binary", "binary_compressed"})
    for (const auto& [type, size] : xyz_types) {
      SCOPED_TRACE(fmt::format("{} {}{}", data, type, size));
      const std::vector<PcdField> fields = {{"rgb", 'U', 4, 1}, {"x", type, size, 1},     {"y", type, size, 1},
                                            {"fpfh", 'F', 4, 3}, {"z", type, size, 1},    {"normal_x", 'F', 4, 1},
                                            {"normal_y", 'F', 4, 1}, {"normal_z", 'F', 4, 1}, {"label", 'I', 2, 1}};
      const bool flt = type == 'F';
      auto coord = [&](std::size_t i, int axis) { return flt ? 0.25 * double(i) - 1.5 * axis : double(i + 2 * axis); };
      auto value = [&](std::size_t i, std::size_t f, int c) -> double {
        const std::string& n = fields[f].name;
        if (n == "x") return coord(i, 0);
        if (n == "y") return coord(i, 1);
        if (n == "z") return coord(i, 2);
        if (n == "normal_x") return 0.0;
        if (n == "normal_y") return 0.6;
        if (n == "normal_z") return 0.8;
        return double(c + 7);
      };
      const fs::path file = tmp / fmt::format("f{}.pcd", file_no++);
      write_bytes(file, make_pcd(fields, 5, 2, data, value));
      CloudFileInfo info;
      const Cloud c = read_cloud(file, &info);
      EXPECT_EQ(info.format, "pcd");
      ASSERT_EQ(c.size(), 10u);
      ASSERT_EQ(c.normals.size(), 10u);
      EXPECT_EQ(info.properties.size(), fields.size());
      for (std::size_t i = 0; i < 10; ++i) {
        // Coordinates up to 10 m from the origin: exact in float, as these are multiples of 1/4.
        EXPECT_EQ(c.point(i), Eigen::Vector3d(coord(i, 0), coord(i, 1), coord(i, 2))) << i;
        EXPECT_EQ(c.normals[i], Eigen::Vector3f(0.f, 0.6f, 0.8f));
      }
    }
}

TEST(CloudPcd, OrganisedCloudWithNanPointsAndSurveyDoubles) {
  TempDir tmp;
  const std::vector<PcdField> fields = {{"x", 'F', 8, 1}, {"y", 'F', 8, 1}, {"z", 'F', 8, 1}};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto value = [&](std::size_t i, std::size_t f, int) {
    if (i % 3 == 1) return nan;  // organised clouds mark missing pixels with NaN
    const double base[3] = {500000.0, 4400000.0, 50.0};
    return base[f] + 0.001 * double(i) + 0.1 * double(f);
  };
  for (const std::string data : {"ascii", "binary", "binary_compressed"}) {
    SCOPED_TRACE(data);
    const fs::path file = tmp / (data + ".pcd");
    write_bytes(file, make_pcd(fields, 4, 3, data, value));
    CloudFileInfo info;
    const Cloud c = read_cloud(file, &info);
    EXPECT_EQ(info.dropped_nonfinite, 4u);
    ASSERT_EQ(c.size(), 8u);
    EXPECT_EQ(info.coord_type, "double");
    std::size_t k = 0;
    for (std::size_t i = 0; i < 12; ++i) {
      if (i % 3 == 1) continue;
      // Local coordinates within 6 mm of the origin: float error < 1e-9 m.
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(c.point(k)[a], value(i, std::size_t(a), 0), 1e-9);
      ++k;
    }
  }
}

TEST(CloudPcd, LzfBackReferences) {
  // "abc" as a literal, then a back reference of length 8 at distance 3 (overlapping copy),
  // then a long reference: ctrl 0xE0 | 0 (len 7 + extra 3 + 2 = 12), distance 1.
  const unsigned char z[] = {2, 'a', 'b', 'c', (6 << 5) | 0, 2, 0xE0, 3, 0};
  const std::string out = cloud_io_detail::lzf_decompress(z, sizeof z, 23, "mem");
  EXPECT_EQ(out, std::string("abcabcabcab") + std::string(12, 'b'));
  EXPECT_THROW(cloud_io_detail::lzf_decompress(z, sizeof z, 22, "mem"), DataError);  // output too small
  EXPECT_THROW(cloud_io_detail::lzf_decompress(z, sizeof z, 24, "mem"), DataError);  // output too large
  const unsigned char before_start[] = {0, 'a', (1 << 5) | 0, 5};
  EXPECT_THROW(cloud_io_detail::lzf_decompress(before_start, sizeof before_start, 4, "mem"), DataError);
  const unsigned char short_literal[] = {5, 'a', 'b'};
  EXPECT_THROW(cloud_io_detail::lzf_decompress(short_literal, sizeof short_literal, 6, "mem"), DataError);
  const unsigned char cut_ref[] = {0, 'a', 0xE0};
  EXPECT_THROW(cloud_io_detail::lzf_decompress(cut_ref, sizeof cut_ref, 12, "mem"), DataError);
}

// ---- XYZ / PTS ----

TEST(CloudText, XyzSeparatorsCommentsAndExtraColumns) {
  TempDir tmp;
  write_bytes(tmp / "a.xyz",
              "# survey export\n// another comment\n\n"
              "500000.001 4400000.002 50.003 17 255 0 0\n"
              "  500001.5,4400001.25,51.0,12\r\n"
              "500002\t4400002;52 9\n"
              "+5.00003e5 4.4e6 -1e-3\n"
              "nan 1 2\ninf 1 2\n");
  CloudFileInfo info;
  const Cloud c = read_cloud(tmp / "a.xyz", &info);
  EXPECT_EQ(info.format, "xyz");
  EXPECT_EQ(info.coord_type, "text");
  EXPECT_EQ(info.dropped_nonfinite, 2u);
  EXPECT_EQ(info.properties, (std::vector<std::string>{"x", "y", "z", "column4", "column5", "column6", "column7"}));
  ASSERT_EQ(c.size(), 4u);
  const Eigen::Vector3d expect[] = {
      {500000.001, 4400000.002, 50.003}, {500001.5, 4400001.25, 51.0}, {500002, 4400002, 52}, {500003, 4400000, -1e-3}};
  // Local coordinates within 27 m of the origin: float half-ulp <= 1e-6 m.
  for (std::size_t i = 0; i < 4; ++i) EXPECT_LT((c.point(i) - expect[i]).cwiseAbs().maxCoeff(), 1e-6) << i;
  for (int k = 0; k < 3; ++k) EXPECT_EQ(info.bbox_max[k], std::max({expect[0][k], expect[1][k], expect[2][k], expect[3][k]}));
  // .txt reads as xyz too.
  write_bytes(tmp / "b.txt", "1 2 3\n");
  EXPECT_EQ(read_cloud(tmp / "b.txt").size(), 1u);
}

TEST(CloudText, PtsBlocks) {
  TempDir tmp;
  write_bytes(tmp / "a.pts", "3\n1 2 3 -1024 10 20 30\n4 5 6 0 1 2 3\n7 8 9 5 5 5 5\n2\n10 11 12\n13 14 15\n");
  CloudFileInfo info;
  const Cloud c = read_cloud(tmp / "a.pts", &info);
  EXPECT_EQ(info.format, "pts");
  ASSERT_EQ(c.size(), 5u);
  EXPECT_EQ(c.point(4), Eigen::Vector3d(13, 14, 15));
  EXPECT_EQ(c.point(0), Eigen::Vector3d(1, 2, 3));
}

// ---- LAS ----

// A LAS file of the given version and point format; `extra` bytes are added to each record.
std::string make_las(int minor, int format, int extra, const std::vector<Eigen::Vector3i>& raw, const Eigen::Vector3d& scale,
                     const Eigen::Vector3d& offset, bool legacy_count = true) {
  static const int kLen[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
  const int header = minor <= 2 ? 227 : minor == 3 ? 235 : 375;
  const int vlr = 54 + 10;  // one VLR of 10 payload bytes between header and points
  std::string s(std::size_t(header), '\0');
  std::memcpy(s.data(), "LASF", 4);
  s[24] = 1;
  s[25] = char(minor);
  std::memcpy(s.data() + 26, "jishou test", 11);
  poke<std::uint16_t>(s, 94, std::uint16_t(header));
  poke<std::uint32_t>(s, 96, std::uint32_t(header + vlr));
  poke<std::uint32_t>(s, 100, 1);
  s[104] = char(format);
  const int len = kLen[format] + extra;
  poke<std::uint16_t>(s, 105, std::uint16_t(len));
  poke<std::uint32_t>(s, 107, legacy_count ? std::uint32_t(raw.size()) : 0u);
  for (int k = 0; k < 3; ++k) {
    poke<double>(s, std::size_t(131 + 8 * k), scale[k]);
    poke<double>(s, std::size_t(155 + 8 * k), offset[k]);
  }
  if (minor >= 4) poke<std::uint64_t>(s, 247, raw.size());
  s += std::string(std::size_t(vlr), 'v');
  for (const auto& p : raw) {
    std::string rec(std::size_t(len), '\x5a');  // non-zero filler in the other fields
    for (int k = 0; k < 3; ++k) poke<std::int32_t>(rec, std::size_t(4 * k), p[k]);
    s += rec;
  }
  return s;
}

TEST(CloudLas, EveryVersionAndPointFormat) {
  TempDir tmp;
  const std::vector<Eigen::Vector3i> raw = {{0, 0, 0}, {123456, -654321, 5000}, {-2000000000, 2000000000, -7}};
  const Eigen::Vector3d scale(0.001, 0.001, 0.0005), offset(500000, 4400000, 50);
  int n = 0;
  for (int minor = 2; minor <= 4; ++minor)
    for (int format = 0; format <= 10; ++format)
      for (int extra : {0, 3}) {
        if (minor < 4 && format > 5) continue;  // formats 6-10 are LAS 1.4
        SCOPED_TRACE(fmt::format("1.{} format {} extra {}", minor, format, extra));
        const fs::path file = tmp / fmt::format("f{}.las", n++);
        write_bytes(file, make_las(minor, format, extra, raw, scale, offset, minor < 4 || extra == 0));
        CloudFileInfo info;
        const Cloud c = read_cloud(file, &info);
        EXPECT_EQ(info.format, "las");
        ASSERT_EQ(c.size(), raw.size());
        EXPECT_EQ(info.properties.back() == "extra_bytes[3]", extra == 3);
        for (std::size_t i = 0; i < raw.size(); ++i)
          for (int k = 0; k < 3; ++k) {
            const double want = raw[i][k] * scale[k] + offset[k];
            EXPECT_EQ(info.bbox_min[k] <= want && want <= info.bbox_max[k], true);
            // Local coordinates up to 2e6 m (scale 1e-3 x 2e9): float half-ulp 0.0625 m. This case
            // is about decoding the records; precision is checked in SurveyOffsets.
            EXPECT_NEAR(c.point(i)[k], want, 0.07);
          }
        for (int k = 0; k < 3; ++k) {
          EXPECT_EQ(info.bbox_min[k], std::min({raw[0][k] * scale[k] + offset[k], raw[1][k] * scale[k] + offset[k],
                                                 raw[2][k] * scale[k] + offset[k]}));
        }
      }
}

// ---- survey offsets ----

TEST(CloudSurvey, OffsetsKeepSubMillimetreGeometryThroughLoadAndRoundTrip) {
  TempDir tmp;
  const Eigen::Vector3d base(500000, 4400000, 50);
  // A 10 m roof section with millimetre detail, in full double coordinates.
  CounterRng rng(42, 0);
  std::vector<Eigen::Vector3d> full(2000);
  for (std::size_t i = 0; i < full.size(); ++i)
    full[i] = base + Eigen::Vector3d(draw_zyx([&] { return rng.uniform(); }).data()).cwiseProduct(Eigen::Vector3d(10, 10, 3)) +
              Eigen::Vector3d::Constant(0.0001 * double(i % 7));
  write_ply(tmp / "survey.ply", full, {}, {}, {.double_positions = true, .comment = ""});
  // After centring, local |coordinates| <= 5 m: float32 spacing at 4-8 m is 2^-21 m = 4.8e-7 m,
  // so each coordinate is off by at most half of that, 2.4e-7 m. Allow 5e-7 (far below 1e-4 m).
  constexpr double kLoad = 5e-7;
  CloudFileInfo info;
  const Cloud c = read_cloud(tmp / "survey.ply", &info);
  ASSERT_EQ(c.size(), full.size());
  for (std::size_t i = 0; i < full.size(); ++i)
    ASSERT_LE((c.point(i) - full[i]).cwiseAbs().maxCoeff(), kLoad) << i;
  // Distances between points too: two roundings.
  EXPECT_NEAR((c.point(0) - c.point(1)).norm(), (full[0] - full[1]).norm(), 2 * std::sqrt(3.0) * kLoad);
  // Round trip: the writer must choose double here (|x| >= 1e5), then the reload rounds once more.
  write_cloud_ply(tmp / "again.ply", c);
  CloudFileInfo info2;
  const Cloud c2 = read_cloud(tmp / "again.ply", &info2);
  EXPECT_EQ(info2.coord_type, "double");
  ASSERT_EQ(c2.size(), full.size());
  for (std::size_t i = 0; i < full.size(); ++i)
    ASSERT_LE((c2.point(i) - full[i]).cwiseAbs().maxCoeff(), 2 * kLoad) << i;
  // The same coordinates in float32 would be off by up to 0.25 m in y (spacing 0.5 m at 4.4e6 m):
  // proof that the check above can fail.
  write_ply(tmp / "float.ply", full, {}, {});
  const Cloud cf = read_cloud(tmp / "float.ply");
  double worst = 0;
  for (std::size_t i = 0; i < full.size(); ++i) worst = std::max(worst, (cf.point(i) - full[i]).cwiseAbs().maxCoeff());
  EXPECT_GT(worst, 0.01);

  // Same geometry through LAS (scale 0.1 mm) and XYZ text.
  std::vector<Eigen::Vector3i> ints;
  for (const auto& p : full) ints.push_back(((p - base) / 1e-4).array().round().cast<int>().matrix());
  write_bytes(tmp / "survey.las", make_las(2, 3, 0, ints, Eigen::Vector3d::Constant(1e-4), base));
  const Cloud cl = read_cloud(tmp / "survey.las");
  ASSERT_EQ(cl.size(), full.size());
  for (std::size_t i = 0; i < full.size(); ++i)  // quantised to 0.05 mm by the scale, plus float rounding
    ASSERT_LE((cl.point(i) - full[i]).cwiseAbs().maxCoeff(), 0.5e-4 + kLoad) << i;
  std::string text;
  for (const auto& p : full) text += fmt::format("{:.6f} {:.6f} {:.6f}\n", p.x(), p.y(), p.z());
  write_bytes(tmp / "survey.xyz", text);
  const Cloud cx = read_cloud(tmp / "survey.xyz");
  ASSERT_EQ(cx.size(), full.size());
  for (std::size_t i = 0; i < full.size(); ++i)  // 6 decimals: 0.5 um, plus float rounding
    ASSERT_LE((cx.point(i) - full[i]).cwiseAbs().maxCoeff(), 0.5e-6 + kLoad) << i;
}

TEST(CloudWriter, PrecisionChoiceAndNormals) {
  TempDir tmp;
  Cloud small;
  small.points = {{0, 0, 0}, {1.5f, -2.25f, 0.125f}};
  small.normals = {{0, 0, 1}, {1, 0, 0}};
  write_cloud_ply(tmp / "small.ply", small);
  CloudFileInfo info;
  Cloud back = read_cloud(tmp / "small.ply", &info);
  EXPECT_EQ(info.coord_type, "float");
  EXPECT_EQ(back.normals, small.normals);
  EXPECT_EQ(back.point(1), Eigen::Vector3d(1.5, -2.25, 0.125));
  write_cloud_ply(tmp / "forced.ply", small, {.force_double = true});
  read_cloud(tmp / "forced.ply", &info);
  EXPECT_EQ(info.coord_type, "double");
  // 20 km: below 1e5, but float32 spacing there is 1.95 mm and 20000.0009 would move by 0.9 mm.
  Cloud mid = small;
  mid.origin = Eigen::Vector3d(20000.0009, 0, 0);
  write_cloud_ply(tmp / "mid.ply", mid);
  back = read_cloud(tmp / "mid.ply", &info);
  EXPECT_EQ(info.coord_type, "double");
  EXPECT_NEAR(back.point(1).x(), 20001.5009, 1e-9);
  Cloud bad = small;
  bad.normals.pop_back();
  EXPECT_THROW(write_cloud_ply(tmp / "bad.ply", bad), UsageError);
  write_cloud_ply(tmp / "empty.ply", Cloud{});
  EXPECT_TRUE(read_cloud(tmp / "empty.ply").empty());
}

TEST(CloudDispatch, PlyNonFinitePointsAreDroppedWithTheirNormals) {
  TempDir tmp;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Eigen::Vector3d> pos = {{1, 2, 3}, {nan, 0, 0}, {3, 4, 7}, {0, 0, -INFINITY}};
  const std::vector<Eigen::Vector3f> nrm = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 1, 0}};
  for (bool dbl : {false, true}) {
    write_ply(tmp / "n.ply", pos, nrm, {}, {.double_positions = dbl, .comment = ""});
    CloudFileInfo info;
    const Cloud c = read_cloud(tmp / "n.ply", &info);
    EXPECT_EQ(info.dropped_nonfinite, 2u);
    EXPECT_EQ(info.points, 2u);
    EXPECT_EQ(c.origin, Eigen::Vector3d(2, 3, 5));
    ASSERT_EQ(c.size(), 2u);
    EXPECT_EQ(c.point(1), Eigen::Vector3d(3, 4, 7));
    EXPECT_EQ(c.normals, (std::vector<Eigen::Vector3f>{{1, 0, 0}, {0, 0, 1}}));
  }
  // The same rows in ascii go through the generic decoder.
  write_bytes(tmp / "a.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                             "property float z\nend_header\n1 2 3\nnan 0 0\n3 4 7\n");
  CloudFileInfo info;
  EXPECT_EQ(read_cloud(tmp / "a.ply", &info).size(), 2u);
  EXPECT_EQ(info.dropped_nonfinite, 1u);
  // Finite but absurd coordinates cannot have float32 offsets.
  write_bytes(tmp / "wide.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\n"
                                "property double z\nend_header\n-1e300 0 0\n1e300 0 0\n");
  expect_error(tmp / "wide.ply", "too large");
  write_bytes(tmp / "wide.xyz", "-1e300 0 0\n1e300 0 0\n");
  expect_error(tmp / "wide.xyz", "too large");
}

TEST(CloudDispatch, ContentMagicWinsOverExtensionAndAllNanIsEmpty) {
  TempDir tmp;
  write_ply(tmp / "x.ply", {{1, 2, 3}}, {}, {});
  fs::copy_file(tmp / "x.ply", tmp / "really_ply.xyz");
  CloudFileInfo info;
  EXPECT_EQ(read_cloud(tmp / "really_ply.xyz", &info).size(), 1u);
  EXPECT_EQ(info.format, "ply");
  write_bytes(tmp / "nan.xyz", "nan nan nan\n1 inf 2\n");
  const Cloud c = read_cloud(tmp / "nan.xyz", &info);
  EXPECT_TRUE(c.empty());
  EXPECT_EQ(info.dropped_nonfinite, 2u);
  EXPECT_EQ(c.origin, Eigen::Vector3d::Zero());
  // read_cloud_bytes detects the format from content, else treats it as xyz.
  EXPECT_EQ(read_cloud_bytes("1 2 3\n4 5 6\n", "mem", "", &info).size(), 2u);
  EXPECT_EQ(info.format, "xyz");
}

// ---- bad inputs ----

TEST(CloudBad, ExtensionsAndMissingFiles) {
  TempDir tmp;
  expect_bad_file(tmp, "scan.foo", "1 2 3\n", "accepted: .ply, .pcd");
  expect_bad_file(tmp, "noext", "1 2 3\n", "accepted");
  expect_bad_file(tmp, "tile.laz", "LASF", "LAZ");
  expect_bad_file(tmp, "tile.LAZ", "LASF", "export as PLY or LAS");
  expect_bad_file(tmp, "scan.e57", "ASTM-E57", "E57 is not supported, export as PLY or LAS");
  expect_bad_file(tmp, "scan_e57.xyz", "ASTM-E57\0\0\0", "E57");
  expect_error<MissingInput>(tmp / "absent.ply", "no such file");
  expect_error<MissingInput>(tmp / "absent.las", "no such file");
  fs::create_directories(tmp / "folder.ply");
  expect_error<MissingInput>(tmp / "folder.ply", "folder");
}

TEST(CloudBad, EmptyAndGarbage) {
  TempDir tmp;
  for (const char* f : {"e.ply", "e.pcd", "e.xyz", "e.pts", "e.las"}) expect_bad_file(tmp, f, "", "");
  expect_bad_file(tmp, "g.ply", "\x89PNG\r\n\x1a\n", "not a PLY");
  expect_bad_file(tmp, "g.pcd", "hello world\n", "unknown PCD header keyword");
  expect_bad_file(tmp, "g.las", "LASX" + std::string(300, '\0'), "LASF");
  expect_bad_file(tmp, "g.xyz", "x y z\n1 2 3\n", "bad number 'x'");
  expect_bad_file(tmp, "c.xyz", "# only comments\n// here\n", "no points");
}

TEST(CloudBad, PcdLies) {
  TempDir tmp;
  const std::string h = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\n";
  expect_bad_file(tmp, "nodata.pcd", h, "no DATA");
  expect_bad_file(tmp, "size.pcd", "FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n", "SIZE has 2");
  expect_bad_file(tmp, "type.pcd", "FIELDS x y z\nSIZE 4 4 2\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n", "unsupported TYPE");
  expect_bad_file(tmp, "points.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nPOINTS 3\nDATA ascii\n1 2 3\n",
                  "differs from WIDTH");
  expect_bad_file(tmp, "nox.pcd", "FIELDS a y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n", "no x, y or z");
  expect_bad_file(tmp, "kind.pcd", h + "DATA binary_zstd\n", "unknown DATA");
  expect_bad_file(tmp, "few.pcd", h + "DATA ascii\n1.000 2.000 3.000\n4.000 5.000 6.000\n", "data has 2");
  expect_bad_file(tmp, "lie.pcd", h + "DATA ascii\n1 2 3\n", "declares 3 points");
  expect_bad_file(tmp, "many.pcd", h + "DATA ascii\n1 2 3\n4 5 6\n7 8 9\n1 1 1\n", "more than the 3");
  expect_bad_file(tmp, "cols.pcd", h + "DATA ascii\n1 2 3\n4 5\n7 8 9 10\n", "line 11 has 2 values");
  expect_bad_file(tmp, "num.pcd", h + "DATA ascii\n1 2 3\n4 five 6\n7 8 9\n", "bad number 'five'");
  expect_bad_file(tmp, "trunc.pcd", h + "DATA binary\n" + std::string(35, '\0'), "truncated");
  expect_bad_file(tmp, "extra.pcd", h + "DATA binary\n" + std::string(37, '\0'), "after the 3 declared");
  std::string zh = h + "DATA binary_compressed\n";
  expect_bad_file(tmp, "z0.pcd", zh + "abc", "size words");
  std::string z = zh;
  append(z, std::uint32_t(100));
  append(z, std::uint32_t(36));
  expect_bad_file(tmp, "z1.pcd", z + std::string(10, '\0'), "exceeds");
  z = zh;
  append(z, std::uint32_t(4));
  append(z, std::uint32_t(40));
  expect_bad_file(tmp, "z2.pcd", z + std::string(4, '\0'), "need 36");
  z = zh;
  append(z, std::uint32_t(3));
  append(z, std::uint32_t(36));
  expect_bad_file(tmp, "z3.pcd", z + std::string("\x1f\0\0", 3), "LZF");
  z = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 100\nDATA binary_compressed\n";
  append(z, std::uint32_t(2));
  append(z, std::uint32_t(1200));  // 2 LZF bytes unpack to at most 264
  expect_bad_file(tmp, "z4.pcd", z + std::string("\xff\x00", 2), "cannot unpack");
  // Huge WIDTH with a tiny body fails before allocating.
  expect_bad_file(tmp, "huge.pcd",
                  "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4000000000000\nHEIGHT 1\nDATA binary\n" + std::string(12, '\0'),
                  "truncated");
  expect_bad_file(tmp, "hugea.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4000000000000\nDATA ascii\n1 2 3\n",
                  "declares 4000000000000");
}

TEST(CloudBad, LasLies) {
  TempDir tmp;
  const std::vector<Eigen::Vector3i> raw = {{1, 2, 3}, {4, 5, 6}};
  const std::string good = make_las(2, 1, 0, raw, Eigen::Vector3d::Constant(0.01), Eigen::Vector3d::Zero());
  ASSERT_NO_THROW(read_cloud_bytes(good, "good.las", "las"));
  expect_bad_file(tmp, "short.las", good.substr(0, 200), "header truncated");
  expect_bad_file(tmp, "trunc.las", good.substr(0, good.size() - 1), "truncated");
  std::string b = good;
  b[25] = 9;
  expect_bad_file(tmp, "ver.las", b, "version 1.9");
  b = good;
  b[104] = char(0x83);
  expect_bad_file(tmp, "laz.las", b, "LAZ (compressed LAS) is not supported, export as PLY or LAS");
  b = good;
  b[104] = 11;
  expect_bad_file(tmp, "fmt.las", b, "point data format 11");
  b = good;
  poke<std::uint16_t>(b, 105, 20);
  expect_bad_file(tmp, "len.las", b, "shorter than");
  b = good;
  poke<std::uint32_t>(b, 107, 4000000000u);
  expect_bad_file(tmp, "count.las", b, "declares 4000000000 points");
  b = good;
  poke<double>(b, 139, 0.0);
  expect_bad_file(tmp, "scale.las", b, "scale");
  b = good;
  poke<double>(b, 163, std::numeric_limits<double>::quiet_NaN());
  expect_bad_file(tmp, "offset.las", b, "offset");
  b = good;
  poke<std::uint32_t>(b, 96, 100);
  expect_bad_file(tmp, "poff.las", b, "offset to point data");
  b = good;
  poke<std::uint16_t>(b, 94, 60000);
  expect_bad_file(tmp, "hsize.las", b, "header size");
  b = make_las(4, 6, 0, raw, Eigen::Vector3d::Constant(0.01), Eigen::Vector3d::Zero());
  poke<std::uint64_t>(b, 247, 3);
  expect_bad_file(tmp, "ext.las", b, "differs from the extended");
}

TEST(CloudBad, TextLies) {
  TempDir tmp;
  expect_bad_file(tmp, "two.xyz", "1 2 3\n4 5\n", "line 2: expected at least 3");
  expect_bad_file(tmp, "num.xyz", "1 2 3\n4 5 6e\n", "bad number '6e'");
  expect_bad_file(tmp, "cnt.pts", "5\n1 2 3\n4 5 6\n", "declares 5 points but the file holds 2");
  expect_bad_file(tmp, "nocount.pts", "1 2 3\n4 5 6\n", "point count line");
  expect_bad_file(tmp, "negcount.pts", "-2\n1 2 3\n", "point count line");
  expect_bad_file(tmp, "huge.pts", "99999999999999999999999\n1 2 3\n", "point count line");
}

TEST(CloudBad, EveryTruncationOfValidFilesFailsCleanly) {
  // Cutting a binary PCD, a compressed PCD or a LAS file anywhere gives a DataError or a
  // shorter valid read, never a crash.
  const std::vector<PcdField> fields = {{"x", 'F', 4, 1}, {"y", 'F', 4, 1}, {"z", 'F', 4, 1}, {"i", 'U', 2, 2}};
  auto v = [](std::size_t i, std::size_t f, int c) { return double(i * 3 + f + std::size_t(c)); };
  for (const std::string data : {"binary", "binary_compressed"}) {
    const std::string full = make_pcd(fields, 4, 1, data, v);
    ASSERT_NO_THROW(read_cloud_bytes(full, "full.pcd", "pcd"));
    const std::size_t need = data == "binary" ? full.size() : full.size() - 17;  // the padding may go
    for (std::size_t n = 0; n < need; ++n)
      EXPECT_THROW(read_cloud_bytes(full.substr(0, n), "cut.pcd", "pcd"), DataError) << data << " " << n;
  }
  const std::string las = make_las(4, 7, 2, {{1, 2, 3}, {4, 5, 6}}, Eigen::Vector3d::Constant(0.01), Eigen::Vector3d::Zero());
  for (std::size_t n = 0; n < las.size(); ++n)
    EXPECT_THROW(read_cloud_bytes(las.substr(0, n), "cut.las", "las"), DataError) << n;
}

// ---- CLI ----

TEST(CloudCli, InfoJsonAndExitCodes) {
  TempDir tmp;
  write_bytes(tmp / "c.xyz", "500000.25 4400000.5 50.125\n500010.75 4400020.25 52.5 9\nnan 0 0\n");
  const auto r = test::run_cli("cloud info '" + (tmp / "c.xyz").string() + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["format"], "xyz");
  EXPECT_EQ(j["points"], 2);
  EXPECT_EQ(j["dropped_nonfinite"], 1);
  // The bounds are the exact file values (dyadic, so exact in double and in JSON).
  EXPECT_EQ(j["bbox"]["min"][0].get<double>(), 500000.25);
  EXPECT_EQ(j["bbox"]["min"][1].get<double>(), 4400000.5);
  EXPECT_EQ(j["bbox"]["max"][1].get<double>(), 4400020.25);
  EXPECT_EQ(j["bbox"]["max"][2].get<double>(), 52.5);
  const auto text = test::run_cli("cloud info '" + (tmp / "c.xyz").string() + "'");
  ASSERT_EQ(text.exit_code, 0);
  EXPECT_NE(text.out.find("4400020.250000"), std::string::npos) << text.out;
  write_bytes(tmp / "bad.ply", "ply\nformat ascii 1.0\nelement vertex 5\n");
  const auto bad = test::run_cli("cloud info '" + (tmp / "bad.ply").string() + "'");
  EXPECT_EQ(bad.exit_code, 65);
  EXPECT_NE(bad.err.find("bad.ply"), std::string::npos) << bad.err;
  const auto missing = test::run_cli("cloud info '" + (tmp / "missing.las").string() + "' --json");
  EXPECT_EQ(missing.exit_code, 66);
  EXPECT_NE(missing.err.find("missing.las"), std::string::npos) << missing.err;
  EXPECT_TRUE(missing.out.empty());
}

}  // namespace
}  // namespace jishou
