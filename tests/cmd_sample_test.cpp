// `jishou sample` end to end: mesh file in, PLY cloud out, summary on stdout, exit codes.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "library/mesh_io.hpp"
#include "library/ply.hpp"
#include "tests/test_support.hpp"

namespace jishou {
namespace {

// Cube [-0.5, 0.5]^3 shifted to survey coordinates: the output must keep millimetres.
Mesh survey_cube(const Eigen::Vector3d& at) {
  Mesh m;
  m.origin = at;
  for (int i = 0; i < 8; ++i) m.vertices.emplace_back(i & 1 ? 0.5f : -0.5f, i & 2 ? 0.5f : -0.5f, i & 4 ? 0.5f : -0.5f);
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.faces.push_back({std::uint32_t(q[0]), std::uint32_t(q[1]), std::uint32_t(q[2])});
    m.faces.push_back({std::uint32_t(q[0]), std::uint32_t(q[2]), std::uint32_t(q[3])});
  }
  return m;
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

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
  EXPECT_EQ(slurp(dir / "out.ply"), slurp(dir / "again.ply"));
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
