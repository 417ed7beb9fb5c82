// `jishou library ...` through the built CLI: init, list --json, show, validate (and its refusal,
// exit 65), export, import, and the starter library as the default --library.
#include <gtest/gtest.h>

#include <cstdlib>
#include <nlohmann/json.hpp>

#include "library/atomic_file.hpp"
#include "library/catalogue.hpp"
#include "library/mesh_io.hpp"
#include "synth/starter_library.hpp"
#include "tests/fixtures.hpp"
#include "tests/test_support.hpp"

using namespace jishou;
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// One starter library written by `jishou library init` for the whole file, and a private cache.
class LibraryCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new test::TempDir();
    ::setenv("JISHOU_CACHE_DIR", (tmp_->path() / "cache").c_str(), 1);
    init_ = new test::CliResult(test::run_cli("library init '" + (tmp_->path() / "lib").string() + "'"));
  }
  static void TearDownTestSuite() {
    ::unsetenv("JISHOU_CACHE_DIR");
    delete init_;
    delete tmp_;
  }
  static fs::path lib() { return tmp_->path() / "lib"; }
  static std::string lib_arg() { return " --library '" + lib().string() + "'"; }
  static test::TempDir* tmp_;
  static test::CliResult* init_;
};
test::TempDir* LibraryCli::tmp_ = nullptr;
test::CliResult* LibraryCli::init_ = nullptr;

}  // namespace

TEST_F(LibraryCli, InitWritesTheStarterLibrary) {
  ASSERT_EQ(init_->exit_code, 0) << init_->err;
  EXPECT_TRUE(fs::is_regular_file(lib() / kCatalogueFile));
  int meshes = 0;
  for (const auto& e : fs::directory_iterator(lib() / "meshes")) meshes += e.path().extension() == ".ply";
  EXPECT_EQ(meshes, 105);
  const auto again = test::run_cli("library init '" + lib().string() + "'");
  EXPECT_EQ(again.exit_code, 2);  // refuses a non-empty folder
  EXPECT_NE(again.err.find("not an empty folder"), std::string::npos) << again.err;
  const fs::path other = tmp_->path() / "via-option";
  EXPECT_EQ(test::run_cli("library init --library '" + other.string() + "'").exit_code, 0);
  EXPECT_TRUE(fs::is_regular_file(other / kCatalogueFile));
  EXPECT_EQ(test::run_cli("library init").exit_code, 2);
}

TEST_F(LibraryCli, ListJson) {
  const auto r = test::run_cli("library list --json" + lib_arg());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  ASSERT_TRUE(j.is_array());
  EXPECT_EQ(j.size(), 105u);
  for (const auto& e : j) {
    EXPECT_TRUE(e["code"].is_string());
    EXPECT_TRUE(e["category"].is_string());
    EXPECT_GT(e["nominal_size_m"].get<double>(), 0.05);
  }
  EXPECT_EQ(j[0]["code"], "DHRDEZS01");
  EXPECT_EQ(j[0]["beast"], "immortal");
  const auto text = test::run_cli("library list" + lib_arg());
  ASSERT_EQ(text.exit_code, 0);
  EXPECT_NE(text.out.find("DHRDEWS01"), std::string::npos);
}

TEST_F(LibraryCli, ShowJsonAndText) {
  const auto r = test::run_cli("library show DHRDEWS01 --json" + lib_arg());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["code"], "DHRDEWS01");
  EXPECT_EQ(j["category"], "wen_shou");
  EXPECT_EQ(j["code_blocks"]["roof_type"]["hanzi"], "重檐庑殿");
  EXPECT_EQ(j["code_blocks"]["component"]["code"], "WS");
  EXPECT_DOUBLE_EQ(j["lod_tolerance_m"].get<double>(), 0.02);
  EXPECT_TRUE(j["proportion_check"]["ok"].get<bool>());
  EXPECT_GE(j["mesh_stats"]["triangles"].get<int>(), 5000);
  const auto ext = j["mesh_stats"]["extent_m"];
  EXPECT_NEAR(ext[0].get<double>() / ext[2].get<double>(), 0.7, 0.7 * 0.05);
  const auto text = test::run_cli("library show DHRDEZS02" + lib_arg());
  ASSERT_EQ(text.exit_code, 0);
  EXPECT_NE(text.out.find("dragon"), std::string::npos);
  EXPECT_NE(text.out.find("double-eave hip roof"), std::string::npos);
}

TEST_F(LibraryCli, ShowRefusesBadAndUnknownCodes) {
  const auto bad = test::run_cli("library show DXRDEWS01" + lib_arg());
  EXPECT_EQ(bad.exit_code, 65);
  EXPECT_NE(bad.err.find("roof type 'DX' is not one of"), std::string::npos) << bad.err;
  const auto absent = test::run_cli("library show DHRDEWS77" + lib_arg());
  EXPECT_EQ(absent.exit_code, 2);
  EXPECT_NE(absent.err.find("no template DHRDEWS77"), std::string::npos) << absent.err;
}

TEST_F(LibraryCli, ValidateAcceptsThenRefusesATamperedCopy) {
  const auto ok = test::run_cli("library validate" + lib_arg());
  EXPECT_EQ(ok.exit_code, 0) << ok.out << ok.err;
  EXPECT_NE(ok.out.find("ok: 105 templates"), std::string::npos);
  // A copy with one mesh changed: exit 65, the reason on stdout (and --json).
  const fs::path copy = tmp_->path() / "tampered";
  fs::copy(lib(), copy, fs::copy_options::recursive);
  std::string bytes = read_file(copy / "meshes/SARDEZS04.ply");
  bytes[bytes.size() - 1] ^= 1;
  test::write_bytes(copy / "meshes/SARDEZS04.ply", bytes);
  const auto refused = test::run_cli("library validate --library '" + copy.string() + "'");
  EXPECT_EQ(refused.exit_code, 65);
  EXPECT_NE(refused.out.find("hash_mismatch"), std::string::npos) << refused.out;
  EXPECT_NE(refused.out.find("SARDEZS04"), std::string::npos);
  const auto js = test::run_cli("library validate --json --library '" + copy.string() + "'");
  EXPECT_EQ(js.exit_code, 65);
  const json j = json::parse(js.out);
  EXPECT_FALSE(j["ok"].get<bool>());
  ASSERT_EQ(j["issues"].size(), 1u);
  EXPECT_EQ(j["issues"][0]["kind"], "hash_mismatch");
  EXPECT_EQ(j["issues"][0]["code"], "SARDEZS04");
}

TEST_F(LibraryCli, ExportGlbAndPly) {
  const fs::path glb = tmp_->path() / "out/chiwen.glb";
  const auto r = test::run_cli("library export DHRDEWS01 --format glb --out '" + glb.string() + "'" + lib_arg());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Library l = load_library(lib());
  const Mesh want = load_mesh(l, *l.find("DHRDEWS01"));
  const Mesh got = read_mesh(glb);
  EXPECT_EQ(got.faces.size(), want.faces.size());
  const auto [lo, hi] = got.local_bounds();
  EXPECT_NEAR(double((hi - lo).maxCoeff()), l.find("DHRDEWS01")->nominal_size_m, 1e-5);
  const fs::path ply = tmp_->path() / "out/lion.ply";
  ASSERT_EQ(test::run_cli("library export SARDEZS04 --out '" + ply.string() + "'" + lib_arg()).exit_code, 0);
  EXPECT_EQ(read_mesh(ply).faces.size(), load_mesh(l, *l.find("SARDEZS04")).faces.size());
  const auto wrong = test::run_cli("library export SARDEZS04 --format glb --out '" + ply.string() + "'" + lib_arg());
  EXPECT_EQ(wrong.exit_code, 2);
  EXPECT_EQ(test::run_cli("library export SARDEZS04 --format obj --out x.obj" + lib_arg()).exit_code, 2);
}

TEST_F(LibraryCli, ImportIntoACopy) {
  const fs::path copy = tmp_->path() / "import";
  fs::copy(lib(), copy, fs::copy_options::recursive);
  const fs::path src = tmp_->path() / "out/import-src.ply";
  ASSERT_EQ(test::run_cli("library export SARDEZS04 --out '" + src.string() + "'" + lib_arg()).exit_code, 0);
  const auto r = test::run_cli("library import '" + src.string() + "' --code SORDEZS01 --beast lion --name-en 'my lion'"
                               " --library '" + copy.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["code"], "SORDEZS01");
  EXPECT_EQ(load_library(copy).entries.size(), 106u);
  EXPECT_EQ(test::run_cli("library validate --library '" + copy.string() + "'").exit_code, 0);
  const auto dup = test::run_cli("library import '" + src.string() + "' --code SORDEZS01 --beast lion"
                                 " --library '" + copy.string() + "'");
  EXPECT_EQ(dup.exit_code, 65);
  EXPECT_NE(dup.err.find("already in the library"), std::string::npos) << dup.err;
}

TEST_F(LibraryCli, ImportAcceptsEveryMeshFormat) {
  // One zou shou box (x/z = 0.5, inside the 0.4-0.6 rule) written as OBJ, STL, OFF and GLB, each
  // imported under its own code into a small library, converted to binary PLY and validated.
  const fs::path dir = tmp_->path() / "formats";
  test::write_small_library(dir / "lib");
  const Mesh box = test::template_box(0.12, 0.1, 0.24);
  test::write_bytes(dir / "beast.obj", test::obj_text(box));
  test::write_bytes(dir / "beast.stl", test::stl_ascii_text(box));
  test::write_bytes(dir / "beast.off", test::off_text(box));
  write_mesh(dir / "beast.glb", box);
  const std::pair<const char*, const char*> cases[] = {
      {"beast.obj", "SARDEZS02"}, {"beast.stl", "SARDEZS03"}, {"beast.off", "SARDEZS04"}, {"beast.glb", "SARDEZS05"}};
  for (const auto& [file, code] : cases) {
    const auto r = test::run_cli("library import '" + (dir / file).string() + "' --code " + code +
                                 " --beast lion --library '" + (dir / "lib").string() + "'");
    ASSERT_EQ(r.exit_code, 0) << file << ": " << r.err;
    const json j = json::parse(r.out);
    EXPECT_EQ(j["mesh"], std::string("meshes/") + code + ".ply") << file;
    EXPECT_NEAR(j["nominal_size_m"].get<double>(), 0.24, 1e-6) << file;  // measured largest extent
  }
  const Library l = load_library(dir / "lib");
  ASSERT_EQ(l.entries.size(), 7u);
  for (const auto& [file, code] : cases) {
    ASSERT_NE(l.find(code), nullptr) << file;
    const Mesh m = load_mesh(l, *l.find(code));
    EXPECT_EQ(m.faces.size(), 12u) << file;  // STL corners merged back to 8 vertices
    EXPECT_EQ(m.vertices.size(), 8u) << file;
    const auto [lo, hi] = m.local_bounds();
    EXPECT_NEAR(double(hi.z() - lo.z()), 0.24, 1e-6) << file;
    EXPECT_NEAR(double(hi.x() - lo.x()), 0.12, 1e-6) << file;
  }
  EXPECT_EQ(test::run_cli("library validate --library '" + (dir / "lib").string() + "'").exit_code, 0);
  // A mesh format jishou does not read: usage error naming the extension.
  test::write_bytes(dir / "beast.3ds", "not a mesh");
  const auto bad = test::run_cli("library import '" + (dir / "beast.3ds").string() +
                                 "' --code SARDEZS06 --beast lion --library '" + (dir / "lib").string() + "'");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find(".3ds"), std::string::npos) << bad.err;
}

TEST_F(LibraryCli, StarterIsTheDefaultLibrary) {
  const auto r = test::run_cli("library list --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out).size(), 105u);
  EXPECT_TRUE(fs::is_regular_file(starter_cache_dir() / kCatalogueFile));
  EXPECT_EQ(test::run_cli("library validate").exit_code, 0);
  EXPECT_EQ(test::run_cli("library show SHRDETS01 --json").exit_code, 0);
}

TEST_F(LibraryCli, HelpHasExamples) {
  for (const char* sub : {"init", "list", "show", "validate", "import", "export"}) {
    const auto r = test::run_cli(std::string("library ") + sub + " --help");
    EXPECT_EQ(r.exit_code, 0) << sub;
    EXPECT_NE(r.out.find("Example:"), std::string::npos) << sub;
  }
}
