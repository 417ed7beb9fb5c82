// The jishou CLI as a whole: every (sub)command's --help explains it with a real example, and the
// documented exit codes (0, 2, 65, 66, 70, 73, 75) come back from the situations they name.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <map>
#include <regex>
#include <set>
#include <string>

#include "tests/fixtures.hpp"
#include "tests/test_support.hpp"

namespace jishou {
namespace {

// Subcommand names listed under "Subcommands:" in a help text.
std::set<std::string> listed_subcommands(const std::string& help) {
  std::set<std::string> names;
  const auto at = help.find("Subcommands:\n");
  if (at == std::string::npos) return names;
  const std::regex row(R"(^  ([a-z]+) )");
  std::size_t pos = at + 13;
  while (pos < help.size()) {
    const std::size_t nl = help.find('\n', pos);
    const std::string line = help.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos);
    if (line.empty()) break;
    std::smatch m;
    if (std::regex_search(line, m, row)) names.insert(m[1]);
    if (nl == std::string::npos) break;
    pos = nl + 1;
  }
  return names;
}

TEST(Cli, EveryCommandHasHelpWithAnExample) {
  const auto top = test::run_cli("--help");
  ASSERT_EQ(top.exit_code, 0);
  EXPECT_NE(top.out.find("Exit codes: 0 ok, 2 usage, 65 bad input data, 66 missing input, 70 internal, 73 cannot create "
                         "output,\n75 temporary failure"),
            std::string::npos) << top.out;
  const std::set<std::string> commands = listed_subcommands(top.out);
  // The commands of the foundation and of the registration engine must all be there.
  for (const char* want : {"library", "cloud", "mesh", "sample", "register", "bench", "about"})
    EXPECT_TRUE(commands.count(want)) << want << " missing from jishou --help";
  int checked = 0;
  for (const std::string& cmd : commands) {
    const auto r = test::run_cli(cmd + " --help");
    ASSERT_EQ(r.exit_code, 0) << cmd;
    EXPECT_NE(r.out.find("Example:\n  jishou " + cmd), std::string::npos) << cmd << ":\n" << r.out;
    ++checked;
    for (const std::string& sub : listed_subcommands(r.out)) {
      const auto s = test::run_cli(cmd + " " + sub + " --help");
      ASSERT_EQ(s.exit_code, 0) << cmd << " " << sub;
      EXPECT_NE(s.out.find("Example:\n  jishou " + cmd + " " + sub), std::string::npos) << cmd << " " << sub;
      ++checked;
    }
  }
  EXPECT_GE(checked, 15);  // 7 commands + library's 6 + cloud info + mesh info
}

TEST(Cli, ExitCodes) {
  test::TempDir dir;
  // 2: usage (no command, an unknown one, a missing required option, a bad value).
  EXPECT_EQ(test::run_cli("").exit_code, 2);
  EXPECT_EQ(test::run_cli("frobnicate").exit_code, 2);
  EXPECT_EQ(test::run_cli("sample SARDEZS01 --points 10").exit_code, 2);  // no --out
  EXPECT_EQ(test::run_cli("sample SARDEZS01 --views -3 --out x.ply").exit_code, 2);
  // 66: missing input, named.
  const auto missing = test::run_cli("cloud info '" + (dir / "absent.las").string() + "'");
  EXPECT_EQ(missing.exit_code, 66);
  EXPECT_NE(missing.err.find("absent.las"), std::string::npos) << missing.err;
  // 65: bad input data, named (a PLY whose header lies about its vertex count).
  test::write_bytes(dir / "lies.ply",
                    "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n"
                    "end_header\n0 0 0\n1 1 1\n");
  const auto bad = test::run_cli("cloud info '" + (dir / "lies.ply").string() + "'");
  EXPECT_EQ(bad.exit_code, 65);
  EXPECT_NE(bad.err.find("lies.ply"), std::string::npos) << bad.err;
  // 73: an output that cannot be made, now or on a retry (no file can be created in /proc).
  test::write_bytes(dir / "cube.obj", test::obj_text(test::cube_mesh()));
  const auto unwritable = test::run_cli("sample '" + (dir / "cube.obj").string() + "' --points 10 --out /proc/jishou.ply");
  EXPECT_EQ(unwritable.exit_code, 73) << unwritable.err;
  // 0, data on stdout and logs on stderr.
  const auto ok = test::run_cli("sample '" + (dir / "cube.obj").string() + "' --points 10 --out '" +
                                (dir / "c.ply").string() + "'");
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_NE(ok.out.find("points 10"), std::string::npos);
  EXPECT_EQ(ok.out.find("info:"), std::string::npos);
  EXPECT_NE(ok.err.find("info: sample: 10 points"), std::string::npos) << ok.err;
}

// The libraries `ldd FILE` lists: name (e.g. "libtbb.so.12") → the path it resolves to (may be empty).
std::map<std::string, std::string> linked_libraries(const std::string& file) {
  std::map<std::string, std::string> names;
  FILE* p = ::popen(("ldd '" + file + "' 2>&1").c_str(), "r");
  if (!p) return names;
  char line[4096];
  while (std::fgets(line, sizeof line, p)) {
    std::string s(line);
    const std::size_t a = s.find_first_not_of(" \t");
    const std::size_t b = s.find_first_of(" \t\n", a);
    if (a == std::string::npos) continue;
    const std::string name = s.substr(a, b == std::string::npos ? std::string::npos : b - a);
    const std::size_t arrow = s.find("=> ");
    const std::size_t end = arrow == std::string::npos ? arrow : s.find(' ', arrow + 3);
    names[name] = arrow == std::string::npos ? "" : s.substr(arrow + 3, end - arrow - 3);
  }
  ::pclose(p);
  return names;
}

// Commands that read no image and run no network never load libjishou_imaging.so (issue 14:
// startup): the CLI links none of its libraries; with the module pointed away those commands still
// work, while one that needs images fails before writing anything, naming the module (exit 70).
TEST(Cli, OnlyImageCommandsLoadTheImagingModule) {
  const std::map<std::string, std::string> libs = linked_libraries(test::cli_path());
  ASSERT_GT(libs.size(), 5u) << "ldd listed nothing";
  for (const char* heavy : {"opencv_imgcodecs", "opencv_dnn", "OpenImageIO", "gdal", "hdf5"})
    for (const auto& [l, path] : libs) EXPECT_EQ(l.find(heavy), std::string::npos) << "the CLI links " << l;
  EXPECT_LE(libs.size(), 60u) << "the CLI's start-up loads too many shared libraries (31 on Debian 12)";

  test::TempDir dir;
  const char* before = std::getenv("JISHOU_IMAGING_MODULE");
  const std::string kept = before ? before : "";
  ASSERT_EQ(::setenv("JISHOU_IMAGING_MODULE", (dir / "absent" / "libjishou_imaging.so").c_str(), 1), 0);
  test::write_bytes(dir / "p.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                   "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n");
  const auto version = test::run_cli("--version");
  const auto info = test::run_cli("cloud info '" + (dir / "p.ply").string() + "'");
  const auto photos = test::run_cli("synth --roof-type SH --grade 1 --photos --out '" + (dir / "s").string() + "'");
  // A library that is there but not a jishou imaging module is refused, not used.
  std::string other;
  for (const auto& [l, path] : libs)
    if (l.rfind("libtbb.so", 0) == 0) other = path;
  ASSERT_FALSE(other.empty()) << "the CLI links no libtbb";
  ASSERT_EQ(::setenv("JISHOU_IMAGING_MODULE", other.c_str(), 1), 0);
  const auto stranger = test::run_cli("synth --roof-type SH --grade 1 --photos --out '" + (dir / "t").string() + "'");
  if (kept.empty()) ::unsetenv("JISHOU_IMAGING_MODULE");
  else ::setenv("JISHOU_IMAGING_MODULE", kept.c_str(), 1);
  EXPECT_EQ(version.exit_code, 0) << version.err;
  EXPECT_EQ(info.exit_code, 0) << info.err;
  EXPECT_EQ(photos.exit_code, 70) << photos.err;
  EXPECT_NE(photos.err.find("cannot load libjishou_imaging.so"), std::string::npos) << photos.err;
  EXPECT_NE(photos.err.find((dir / "absent").string()), std::string::npos) << photos.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "s" / "scan.ply")) << "synth wrote before it knew it could finish";
  EXPECT_EQ(stranger.exit_code, 70) << stranger.err;
  EXPECT_NE(stranger.err.find("not a jishou imaging module"), std::string::npos) << stranger.err;
}

TEST(Cli, MeshInfoReportsDroppedTriangles) {
  test::TempDir dir;
  // 5 vertices (one NaN), 5 triangles: 2 good, 1 degenerate (repeated index), 1 with the NaN
  // corner, 1 with an index out of range.
  test::write_bytes(dir / "m.off",
                    "OFF\n5 5 0\n0 0 0\n1 0 0\n0 1 0\nnan 0 0\n0 0 1\n"
                    "3 0 1 2\n3 0 1 4\n3 0 0 1\n3 0 3 1\n3 0 1 9\n");
  const auto r = test::run_cli("mesh info '" + (dir / "m.off").string() + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["format"], "off");
  EXPECT_EQ(j["triangles_read"].get<int>(), 5);
  EXPECT_EQ(j["triangles"].get<int>(), 2);
  EXPECT_EQ(j["dropped"]["degenerate"].get<int>(), 1);
  EXPECT_EQ(j["dropped"]["nonfinite"].get<int>(), 1);
  EXPECT_EQ(j["dropped"]["bad_index"].get<int>(), 1);
  EXPECT_EQ(j["vertices"].get<int>(), 4);                // the NaN vertex removed
  EXPECT_NEAR(j["area"].get<double>(), 1.0, 1e-12);      // two right triangles of area 1/2
  const auto text = test::run_cli("mesh info '" + (dir / "m.off").string() + "'");
  EXPECT_NE(text.out.find("dropped     1 degenerate, 1 non-finite, 1 bad index"), std::string::npos) << text.out;
  test::write_bytes(dir / "none.off", "OFF\n3 1 0\n0 0 0\n0 0 0\n0 0 0\n3 0 1 2\n");
  const auto none = test::run_cli("mesh info '" + (dir / "none.off").string() + "'");
  EXPECT_EQ(none.exit_code, 65);
  EXPECT_NE(none.err.find("none.off: no usable triangle"), std::string::npos) << none.err;
}

TEST(Cli, MeshInfoOnTheSharedFigurine) {
  JISHOU_REQUIRE_SHARED(shared);
  const auto r = test::run_cli("mesh info '" + (shared / "data/cgal-scanned-figurines/lion-head.off").string() + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["vertices"].get<int>(), 8356);  // the file's header counts; a clean mesh drops nothing
  EXPECT_EQ(j["triangles"].get<int>(), 16674);
  EXPECT_EQ(j["triangles_read"].get<int>(), 16674);
}

}  // namespace
}  // namespace jishou
