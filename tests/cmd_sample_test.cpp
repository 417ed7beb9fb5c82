// `jishou sample` end to end: mesh file in, PLY cloud out, summary on stdout, exit codes.
#include <gtest/gtest.h>

#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "library/catalogue.hpp"
#include "library/mesh_io.hpp"
#include "library/ply.hpp"
#include "synth/starter_library.hpp"
#include "tests/fixtures.hpp"
#include "tests/test_support.hpp"

namespace jishou {
namespace {

// Cube [-0.5, 0.5]^3 shifted to survey coordinates: the output must keep millimetres.
Mesh survey_cube(const Eigen::Vector3d& at) { return test::cube_mesh(0.5f, at); }

TEST(CmdSample, AreaSamplingOfASurveyPlacedCube) {
  test::TempDir dir;
  const Eigen::Vector3d at(500000.0, 4400000.0, 50.0);
  write_mesh(dir / "cube.ply", survey_cube(at));
  const auto r = test::run_cli("sample '" + (dir / "cube.ply").string() + "' --points 2000 --seed 5 --out '" +
                               (dir / "out.ply").string() + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["points"].get<int>(), 2000);
  EXPECT_EQ(j["mode"].get<std::string>(), "area");
  EXPECT_NEAR(j["area_m2"].get<double>(), 6.0, 1e-9);
  const PlyData ply = read_ply(dir / "out.ply");
  ASSERT_EQ(ply.positions.size(), 2000u);
  ASSERT_EQ(ply.normals.size(), 2000u);
  for (std::size_t i = 0; i < ply.positions.size(); ++i) {
    const Eigen::Vector3d local = ply.positions[i] - at;
    EXPECT_NEAR(local.cwiseAbs().maxCoeff(), 0.5, 1e-5) << i;  // on the surface to 10 um
    EXPECT_LE(local.cwiseAbs().maxCoeff(), 0.5 + 1e-5);
    EXPECT_NEAR(double(ply.normals[i].norm()), 1.0, 1e-6);
  }
  // Same seed, same file bytes (the PLY comment holds only the file name and the seed).
  const auto again = test::run_cli("sample '" + (dir / "cube.ply").string() + "' --points 2000 --seed 5 --out '" +
                                   (dir / "again.ply").string() + "'");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(test::file_bytes(dir / "out.ply"), test::file_bytes(dir / "again.ply"));
  EXPECT_NE(again.out.find("points 2000"), std::string::npos) << again.out;
}

TEST(CmdSample, VirtualScanAndSpacing) {
  test::TempDir dir;
  write_mesh(dir / "cube.ply", survey_cube(Eigen::Vector3d::Zero()));
  const auto r = test::run_cli("sample '" + (dir / "cube.ply").string() +
                               "' --views 3 --elevation 20 --rays 4000 --noise 0.001 --out '" +
                               (dir / "scan.ply").string() + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["mode"].get<std::string>(), "scan");
  EXPECT_EQ(j["rays"].get<int>(), 3 * 3969);  // round(sqrt(4000))^2 = 63^2 = 3969 per view
  EXPECT_EQ(read_ply(dir / "scan.ply").positions.size(), j["points"].get<std::size_t>());
  EXPECT_GT(j["points"].get<int>(), 1000);

  const auto s = test::run_cli("sample '" + (dir / "cube.ply").string() + "' --spacing 0.03 --out '" +
                               (dir / "sp.ply").string() + "' --json");
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const auto js = nlohmann::json::parse(s.out);
  // N = round(ln2 * 6 / (pi * 0.03^2)) = 1471; measured median within 15 % (see sampling_test).
  EXPECT_EQ(js["points"].get<int>(), 1471);
  EXPECT_NEAR(js["median_spacing_m"].get<double>(), 0.03, 0.15 * 0.03);
}

TEST(CmdSample, LibraryCodeFromALibraryFolder) {
  test::TempDir dir;
  test::write_small_library(dir / "lib");
  const std::string lib = " --library '" + (dir / "lib").string() + "'";
  const auto r = test::run_cli("sample SARDEZS01 --points 3000 --seed 2 --out '" + (dir / "lion.ply").string() +
                               "' --json" + lib);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["input"].get<std::string>(), "SARDEZS01");
  // The template is a 0.1 x 0.08 x 0.2 m box: area 2 (0.008 + 0.02 + 0.016) = 0.088 m^2 (float
  // corners: 1e-7 relative).
  EXPECT_NEAR(j["area_m2"].get<double>(), 0.088, 1e-7);
  const PlyData ply = read_ply(dir / "lion.ply");
  ASSERT_EQ(ply.positions.size(), 3000u);
  EXPECT_EQ(ply.position_type, "float");  // template-frame coordinates fit float32
  for (const auto& p : ply.positions) {
    // On the box surface (template frame: centred in x, y; base at z = 0) to float precision.
    const double dx = 0.05 - std::abs(p.x()), dy = 0.04 - std::abs(p.y()), dz = std::min(p.z(), 0.2 - p.z());
    ASSERT_GE(std::min({dx, dy, dz}), -1e-6) << p.transpose();
    ASSERT_LE(std::min({dx, dy, dz}), 1e-6) << p.transpose();
  }
  // A virtual scan of another code of the same library.
  const auto scan = test::run_cli("sample SHRDETS01 --views 2 --rays 2500 --out '" + (dir / "ts.ply").string() +
                                  "' --json" + lib);
  ASSERT_EQ(scan.exit_code, 0) << scan.err;
  EXPECT_GT(nlohmann::json::parse(scan.out)["points"].get<int>(), 500);
  // A malformed code names the bad block (exit 65), an unknown one the library (exit 65).
  const auto bad = test::run_cli("sample SXRDEZS01 --points 10 --out '" + (dir / "x.ply").string() + "'" + lib);
  EXPECT_EQ(bad.exit_code, 65);
  EXPECT_NE(bad.err.find("roof type 'SX'"), std::string::npos) << bad.err;
  const auto unknown = test::run_cli("sample SARDEZS09 --points 10 --out '" + (dir / "x.ply").string() + "'" + lib);
  EXPECT_EQ(unknown.exit_code, 65);
  EXPECT_NE(unknown.err.find("no such code"), std::string::npos) << unknown.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.ply"));
}

TEST(CmdSample, PlacedAndTurnedIntoSurveyCoordinates) {
  test::TempDir dir;
  test::write_small_library(dir / "lib");
  const Eigen::Vector3d at(500000.0, 4400000.0, 50.0);
  const auto r = test::run_cli("sample SARDEZS01 --points 2000 --at 500000 4400000 50 --yaw 90 --out '" +
                               (dir / "placed.ply").string() + "' --json --library '" + (dir / "lib").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const PlyData ply = read_ply(dir / "placed.ply");
  ASSERT_EQ(ply.positions.size(), 2000u);
  EXPECT_EQ(ply.position_type, "double");  // survey coordinates: float32 would lose millimetres
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& p : ply.positions) {
    // The 0.1 (x) by 0.08 (y) box turned by 90 degrees: 0.08 along x, 0.1 along y, base at z = 50 m.
    const Eigen::Vector3d q = p - at;
    const double dx = 0.04 - std::abs(q.x()), dy = 0.05 - std::abs(q.y()), dz = std::min(q.z(), 0.2 - q.z());
    ASSERT_NEAR(std::min({dx, dy, dz}), 0.0, 1e-6) << q.transpose();  // on the surface to float precision
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  // 2000 samples reach the box edges to within a few millimetres.
  EXPECT_NEAR(hi.x() - lo.x(), 0.08, 0.005);
  EXPECT_NEAR(hi.y() - lo.y(), 0.10, 0.005);
  const auto bad = test::run_cli("sample SARDEZS01 --points 10 --at 1 2 --out '" + (dir / "x.ply").string() +
                                 "' --library '" + (dir / "lib").string() + "'");
  EXPECT_EQ(bad.exit_code, 2);  // --at takes three values
}

TEST(CmdSample, LibraryCodeFromTheStarterLibrary) {
  test::TempDir dir;
  ::setenv("JISHOU_CACHE_DIR", (dir / "cache").c_str(), 1);  // a private starter library cache
  const auto r = test::run_cli("sample DHRDEWS01 --points 5000 --out '" + (dir / "wen.ply").string() + "' --json");
  const std::filesystem::path cache = starter_cache_dir();
  ::unsetenv("JISHOU_CACHE_DIR");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Library lib = load_library(cache);  // `sample` materialised the starter library there
  ASSERT_NE(lib.find("DHRDEWS01"), nullptr);
  const double nominal = lib.find("DHRDEWS01")->nominal_size_m;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["points"].get<int>(), 5000);
  const PlyData ply = read_ply(dir / "wen.ply");
  ASSERT_EQ(ply.positions.size(), 5000u);
  // The template stands on z = 0 (metres); a wen shou is taller than wide (7:10), so its height
  // is the nominal size (largest extent); area samples reach within 1/2 of it at least.
  double zmin = 1e9, zmax = -1e9;
  for (const auto& p : ply.positions) {
    zmin = std::min(zmin, p.z());
    zmax = std::max(zmax, p.z());
  }
  EXPECT_GE(zmin, -1e-4);
  EXPECT_LE(zmax, nominal + 1e-4);
  EXPECT_GT(zmax, 0.5 * nominal);
}

TEST(CmdSample, MatchDensityOfACollectedCloud) {
  test::TempDir dir;
  write_mesh(dir / "cube.ply", survey_cube(Eigen::Vector3d::Zero()));
  // The "collected" cloud: the same cube, twice as large, sampled at 0.04 m.
  Mesh big = survey_cube(Eigen::Vector3d(10.0, 20.0, 0.0));
  for (auto& v : big.vertices) v *= 2.0f;
  write_mesh(dir / "big.ply", big);
  ASSERT_EQ(test::run_cli("sample '" + (dir / "big.ply").string() + "' --spacing 0.04 --out '" +
                          (dir / "scan.ply").string() + "'")
                .exit_code,
            0);
  const std::string cube = "sample '" + (dir / "cube.ply").string() + "' --match-density '" +
                           (dir / "scan.ply").string() + "'";
  // Scale hint 1: the cube's samples get the scan's spacing itself.
  const auto same = test::run_cli(cube + " --out '" + (dir / "m1.ply").string() + "' --json");
  ASSERT_EQ(same.exit_code, 0) << same.err;
  const auto j1 = nlohmann::json::parse(same.out);
  const double scan_spacing = j1["match_density"]["cloud_median_spacing_m"].get<double>();
  EXPECT_NEAR(scan_spacing, 0.04, 0.15 * 0.04);  // i.i.d. samples: median within 15 % (see sampling_test)
  EXPECT_NEAR(j1["median_spacing_m"].get<double>(), scan_spacing, 0.15 * scan_spacing);
  // Eq. 1: the scan is the template scaled by 2, so the hint is 2 (mean centroid distances of
  // 20000 samples agree to well under 3 %), and the template gets the scan's point count: a
  // quarter of the area at half the spacing.
  const auto eq1 = test::run_cli(cube + " --scale-hint eq1 --out '" + (dir / "m2.ply").string() + "' --json");
  ASSERT_EQ(eq1.exit_code, 0) << eq1.err;
  const auto j2 = nlohmann::json::parse(eq1.out);
  EXPECT_NEAR(j2["match_density"]["scale_hint"].get<double>(), 2.0, 0.06);
  const double scan_points = j2["match_density"]["cloud_points"].get<double>();
  EXPECT_NEAR(j2["points"].get<double>(), scan_points, 0.35 * scan_points);  // spacing^2 within 15 % each way
  EXPECT_NEAR(j2["median_spacing_m"].get<double>(), scan_spacing / 2.0, 0.15 * scan_spacing);
  // Refusals: with --points, with a bad hint, a missing cloud.
  EXPECT_EQ(test::run_cli(cube + " --points 10 --out '" + (dir / "x.ply").string() + "'").exit_code, 2);
  EXPECT_EQ(test::run_cli(cube + " --scale-hint -1 --out '" + (dir / "x.ply").string() + "'").exit_code, 2);
  EXPECT_EQ(test::run_cli(cube + " --scale-hint two --out '" + (dir / "x.ply").string() + "'").exit_code, 2);
  EXPECT_EQ(test::run_cli("sample '" + (dir / "cube.ply").string() + "' --match-density '" +
                          (dir / "absent.ply").string() + "' --out '" + (dir / "x.ply").string() + "'")
                .exit_code,
            66);
}

TEST(CmdSample, BadInputsGiveExitCodesAndNameTheFile) {
  test::TempDir dir;
  const std::string out = " --out '" + (dir / "o.ply").string() + "'";
  const auto missing = test::run_cli("sample '" + (dir / "nope.ply").string() + "' --points 10" + out);
  EXPECT_EQ(missing.exit_code, 66);
  EXPECT_NE(missing.err.find("nope.ply"), std::string::npos) << missing.err;

  test::write_bytes(dir / "bad.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n");  // header lies: 3 vertices, 2 given
  const auto bad = test::run_cli("sample '" + (dir / "bad.off").string() + "' --points 10" + out);
  EXPECT_EQ(bad.exit_code, 65);
  EXPECT_NE(bad.err.find("bad.off"), std::string::npos) << bad.err;

  write_mesh(dir / "cube.ply", survey_cube(Eigen::Vector3d::Zero()));
  const std::string cube = "sample '" + (dir / "cube.ply").string() + "'";
  EXPECT_EQ(test::run_cli(cube + " --points 10 --spacing 0.1" + out).exit_code, 2);
  EXPECT_EQ(test::run_cli(cube + out).exit_code, 2);                    // neither in area mode
  EXPECT_EQ(test::run_cli(cube + " --points 10 --noise 0.1" + out).exit_code, 2);  // noise needs views
  EXPECT_EQ(test::run_cli(cube + " --points 10 --out '" + (dir / "o.xyz").string() + "'").exit_code, 2);
  EXPECT_EQ(test::run_cli(cube + " --views 2 --distance 0.5" + out).exit_code, 2);
  EXPECT_FALSE(std::filesystem::exists(dir / "o.ply"));
}

}  // namespace
}  // namespace jishou
