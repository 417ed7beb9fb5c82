// Writes a small seed corpus for the fuzz targets: make_seeds OUT_DIR creates OUT_DIR/fuzz_NAME/
// with a few valid files per format (binary ones built here byte by byte).
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace {
namespace fs = std::filesystem;

template <typename T>
void put(std::string& s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  s.append(b, sizeof(T));
}
template <typename T>
void poke(std::string& s, std::size_t at, T v) {
  std::memcpy(s.data() + at, &v, sizeof(T));
}

void write(const fs::path& dir, const std::string& name, const std::string& bytes) {
  fs::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
}

std::string ply_binary(bool big) {
  std::string s = std::string("ply\nformat ") + (big ? "binary_big_endian" : "binary_little_endian") +
                  " 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                  "property uchar red\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) {
      float f = float(i == k);
      std::uint32_t u;
      std::memcpy(&u, &f, 4);
      if (big) u = __builtin_bswap32(u);
      put(s, u);
    }
    s.push_back(char(200));
  }
  s.push_back(3);
  for (std::uint32_t v = 0; v < 3; ++v) put(s, big ? __builtin_bswap32(v) : v);
  return s;
}

std::string las(int minor, int format, std::size_t len) {
  const std::size_t header = minor <= 2 ? 227 : minor == 3 ? 235 : 375;
  std::string s(header, '\0');
  std::memcpy(s.data(), "LASF", 4);
  s[24] = 1;
  s[25] = char(minor);
  poke<std::uint16_t>(s, 94, std::uint16_t(header));
  poke<std::uint32_t>(s, 96, std::uint32_t(header));
  s[104] = char(format);
  poke<std::uint16_t>(s, 105, std::uint16_t(len));
  poke<std::uint32_t>(s, 107, 2);
  for (int k = 0; k < 3; ++k) poke<double>(s, std::size_t(131 + 8 * k), 0.01);
  poke<double>(s, 155, 500000.0);
  if (minor >= 4) poke<std::uint64_t>(s, 247, 2);
  for (int i = 0; i < 2; ++i) {
    std::string rec(len, '\0');
    poke<std::int32_t>(rec, 0, 100 * i);
    poke<std::int32_t>(rec, 4, -7 * i);
    poke<std::int32_t>(rec, 8, 3);
    s += rec;
  }
  return s;
}

std::string pcd(const std::string& data) {
  std::string s = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\n"
                  "WIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA " + data + "\n";
  if (data == "ascii") return s + "1 2 3 4\nnan 0.5 -1e3 7\n";
  std::string rows;
  if (data == "binary") {
    for (int i = 0; i < 2; ++i) {
      put(rows, float(i));
      put(rows, 2.0f);
      put(rows, -1.5f);
      put(rows, std::uint32_t(7));
    }
    return s + rows;
  }
  // One block per field: x, y and z are all {1, 2}, so the LZF stream can use a back reference.
  std::string block;
  put(block, 1.0f);
  put(block, 2.0f);
  std::string rgb;
  put(rgb, std::uint32_t(9));
  put(rgb, std::uint32_t(9));
  std::string z;
  z.push_back(char(7));  // literal run of 8 bytes: the x block
  z += block;
  z.push_back(char(0xE0));  // back reference: length 7 + 7 + 2 = 16, distance 7 + 1 = 8
  z.push_back(char(7));
  z.push_back(char(7));
  z.push_back(char(7));  // literal run of 8 bytes: the rgb block
  z += rgb;
  put(s, std::uint32_t(z.size()));
  put(s, std::uint32_t(32));
  return s + z;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_seeds OUT_DIR\n");
    return 2;
  }
  const fs::path out = argv[1];
  const fs::path ply = out / "fuzz_ply";
  write(ply, "ascii.ply",
        "ply\nformat ascii 1.0\ncomment c\nobj_info o\nelement vertex 4\nproperty float x\nproperty float y\n"
        "property float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face 2\n"
        "property list uchar int vertex_indices\nelement range_grid 2\nproperty list uchar int idx\nend_header\n"
        "0 0 0 0 0 1\n1 0 0 0 0 1\n1 1 0 0 0 1\n0 1 0 0 0 1\n4 0 1 2 3\n3 0 9 1\n1 0\n0\n");
  write(ply, "le.ply", ply_binary(false));
  write(ply, "be.ply", ply_binary(true));
  write(ply, "double.ply",
        "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty double x\nproperty double y\n"
        "property double z\nend_header\n" + std::string(24, '\0'));
  const fs::path p = out / "fuzz_pcd";
  write(p, "ascii.pcd", pcd("ascii"));
  write(p, "binary.pcd", pcd("binary"));
  write(p, "compressed.pcd", pcd("binary_compressed"));
  const fs::path l = out / "fuzz_las";
  write(l, "v12f3.las", las(2, 3, 34));
  write(l, "v13f1.las", las(3, 1, 30));
  write(l, "v14f7.las", las(4, 7, 36));
  write(out / "fuzz_xyz", "a.xyz", "# c\n500000.1 4400000.2 50.3 1 2 3\n1,2,3\n// x\n4\t5;6\n");
  write(out / "fuzz_pts", "a.pts", "2\n1 2 3 4 5 6 7\n4 5 6 1 1 1 1\n1\n7 8 9\n");
  // Seeds for the mesh readers (targets of another slice; unused when those targets are absent).
  write(out / "fuzz_off", "a.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n4 0 1 2 3\n");
  write(out / "fuzz_obj", "a.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\nf -1 -2 -3\n");
  write(out / "fuzz_stl", "a.stl",
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
        "endsolid t\n");
  std::string stl(80, '\0');
  put(stl, std::uint32_t(1));
  for (int i = 0; i < 12; ++i) put(stl, float(i % 3 == 0));
  stl += std::string(2, '\0');
  write(out / "fuzz_stl", "b.stl", stl);
  // Component codes (valid and one per faulty block) and a catalogue.json with two entries.
  const char* codes[] = {"DHRDEWS01", "SARDEZS12", "SFRTIGT99", "DHRDEWS00", "dhRDEWS01", "DHXDEWS01", "DHRDEXX01"};
  for (std::size_t i = 0; i < sizeof(codes) / sizeof(codes[0]); ++i)
    write(out / "fuzz_code", "c" + std::to_string(i), codes[i]);
  const std::string hash(64, 'a');
  write(out / "fuzz_catalogue", "catalogue.json",
        "{\"format\": \"jishou-library\", \"schema_version\": 1, \"name\": \"seed\", \"description\": \"d\",\n"
        " \"entries\": [\n"
        "  {\"code\": \"SARDEZS01\", \"names\": {\"english\": \"dragon\", \"pinyin\": \"long\", \"hanzi\": \"\u9f99\"},\n"
        "   \"category\": \"zou_shou\", \"beast\": \"dragon\", \"lod\": 300, \"nominal_size_m\": 0.25,\n"
        "   \"units\": \"cm\", \"up_axis\": \"+y\", \"proportion_rule\": \"zou_shou\", \"location\": \"ridge\",\n"
        "   \"function\": \"f\", \"cultural_note\": \"n\", \"mesh\": \"meshes/SARDEZS01.ply\", \"sha256\": \"" + hash + "\"},\n"
        "  {\"code\": \"SHRTIGT01\", \"names\": {\"english\": \"tile end\"}, \"category\": \"other\", \"lod\": 500,\n"
        "   \"nominal_size_m\": 0.18, \"mesh\": \"m/t.glb\", \"sha256\": \"" + hash + "\"}]}\n");
  return 0;
}
