// The starter library: counts, beasts, rules, sizes, closed surfaces, determinism (also across
// thread counts), distinct shapes, asymmetry, the written folder, and the cached default library.
#include <gtest/gtest.h>
#include <oneapi/tbb/global_control.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "library/atomic_file.hpp"
#include "library/catalogue.hpp"
#include "synth/procedural_shapes.hpp"
#include "synth/shape_stats.hpp"
#include "synth/starter_library.hpp"
#include "tests/test_support.hpp"

using namespace jishou;
namespace fs = std::filesystem;

namespace {

const std::vector<StarterTemplate>& starter() {
  static const std::vector<StarterTemplate> t = generate_starter_templates();
  return t;
}

bool same_mesh(const Mesh& a, const Mesh& b) {
  return a.vertices.size() == b.vertices.size() && a.faces == b.faces &&
         std::memcmp(a.vertices.data(), b.vertices.data(), a.vertices.size() * sizeof(Eigen::Vector3f)) == 0;
}

// (min, max) nominal size in metres a template of this kind may have.
std::pair<double, double> plausible_size(const Entry& e) {
  const ComponentCode c = parse_code(e.code);
  switch (e.category) {
    case Category::zou_shou: return {0.2, 0.5};
    case Category::wen_shou: return {1.0, 3.4};
    case Category::chui_shou: return {0.4, 1.0};
    case Category::tao_shou: return {0.3, 0.6};
    case Category::other: break;
  }
  if (c.structure == "TI") return {0.1, 0.2};  // tile ends
  return {0.15, 1.2};                          // finials, ridge ornaments
}

}  // namespace

TEST(Starter, CountsPerCategoryAndUniqueCodes) {
  std::map<Category, int> n;
  std::set<std::string> codes;
  for (const auto& t : starter()) {
    ++n[t.entry.category];
    EXPECT_TRUE(codes.insert(t.entry.code).second) << t.entry.code;
    EXPECT_EQ(category_for_code(parse_code(t.entry.code)), t.entry.category) << t.entry.code;
  }
  EXPECT_EQ(starter().size(), 105u);
  EXPECT_EQ(n[Category::chui_shou], 16);
  EXPECT_EQ(n[Category::tao_shou], 12);
  EXPECT_EQ(n[Category::wen_shou], 18);
  EXPECT_EQ(n[Category::zou_shou], 32);
  EXPECT_EQ(n[Category::other], 27);
}

TEST(Starter, AllTenBeastsAndTheImmortalInSeveralVariants) {
  std::map<Beast, int> n;
  for (const auto& t : starter()) {
    if (t.entry.category == Category::zou_shou) {
      EXPECT_NE(t.entry.beast, Beast::none) << t.entry.code;
      ++n[t.entry.beast];
    } else {
      EXPECT_EQ(t.entry.beast, Beast::none) << t.entry.code;
    }
  }
  for (const auto& b : ridge_row_order()) EXPECT_GE(n[b.beast], 2) << to_string(b.beast);
  EXPECT_EQ(n.size(), 11u);
  // The xing shi (tenth beast) only on DH roofs.
  for (const auto& t : starter())
    if (t.entry.beast == Beast::xing_shi) {
      EXPECT_EQ(t.entry.code.substr(0, 2), "DH");
    }
}

TEST(Starter, EveryProportionRuleHolds) {
  for (const auto& t : starter()) {
    EXPECT_EQ(t.entry.proportion_rule, proportion_rule_for(t.entry.category).id);
    const RuleCheck r = check_proportions(proportion_rule_for(t.entry.category), t.mesh);
    EXPECT_TRUE(r.ok) << t.entry.code << ": " << (r.reasons.empty() ? "" : r.reasons[0]);
  }
}

TEST(Starter, TriangleCountsSizesAndFrame) {
  for (const auto& t : starter()) {
    const std::string& code = t.entry.code;
    EXPECT_GE(t.mesh.faces.size(), 5000u) << code;
    EXPECT_LE(t.mesh.faces.size(), 50000u) << code;
    const auto [lo, hi] = t.mesh.local_bounds();
    const double size = double((hi - lo).maxCoeff());
    // Nominal size = largest extent; float32 vertices of <= 3.4 m keep it to ~1e-6 relative.
    EXPECT_NEAR(size, t.entry.nominal_size_m, 1e-5 * t.entry.nominal_size_m) << code;
    const auto [smin, smax] = plausible_size(t.entry);
    EXPECT_GE(t.entry.nominal_size_m, smin) << code;
    EXPECT_LE(t.entry.nominal_size_m, smax) << code;
    EXPECT_NEAR(lo.z(), 0.0, 1e-7) << code << ": base at z = 0";
    EXPECT_NEAR(lo.x() + hi.x(), 0.0, 1e-5) << code << ": centred in x";
    EXPECT_NEAR(lo.y() + hi.y(), 0.0, 1e-5) << code << ": centred in y";
    EXPECT_TRUE(t.mesh.origin.isZero());
    EXPECT_EQ(t.entry.up_axis, "+z");
    EXPECT_EQ(t.entry.units, "m");
  }
}

TEST(Starter, ClosedOutwardSurfaces) {
  for (const auto& t : starter()) {
    // Each directed edge appears once and its reverse once: closed, consistently oriented parts.
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
    for (const auto& f : t.mesh.faces)
      for (int k = 0; k < 3; ++k) ++edges[{f[k], f[(k + 1) % 3]}];
    std::size_t bad = 0;
    for (const auto& [e, n] : edges) {
      auto rev = edges.find({e.second, e.first});
      if (n != 1 || rev == edges.end() || rev->second != 1) ++bad;
    }
    EXPECT_EQ(bad, 0u) << t.entry.code;
    // Outward orientation: the signed volume (divergence theorem) is positive.
    double vol = 0;
    for (const auto& f : t.mesh.faces)
      vol += t.mesh.vertices[f[0]].cast<double>().dot(
                 t.mesh.vertices[f[1]].cast<double>().cross(t.mesh.vertices[f[2]].cast<double>())) / 6.0;
    EXPECT_GT(vol, 0.0) << t.entry.code;
  }
}

TEST(Starter, DeterministicAtAnyThreadCount) {
  std::vector<StarterTemplate> one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = generate_starter_templates();
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = generate_starter_templates();
  }
  ASSERT_EQ(one.size(), starter().size());
  ASSERT_EQ(two.size(), starter().size());
  for (std::size_t i = 0; i < one.size(); ++i) {
    EXPECT_TRUE(same_mesh(one[i].mesh, starter()[i].mesh)) << one[i].entry.code;
    EXPECT_TRUE(same_mesh(two[i].mesh, starter()[i].mesh)) << two[i].entry.code;
    EXPECT_EQ(entry_to_json(one[i].entry), entry_to_json(two[i].entry));
  }
}

TEST(Starter, GenerationIsFastSingleThreaded) {
  tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
  const auto t0 = std::chrono::steady_clock::now();
  const auto t = generate_starter_templates();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(t.size(), 105u);
  // About 0.15 s in a Release build on the 2-core CI machine, 2 s under the sanitizers.
  EXPECT_LT(s, 2.0 * test::kSanitizerSlowdown) << "generation took " << s << " s";
}

TEST(Starter, DistinctShapes) {
  // The descriptor ignores per-axis scaling: a rescaled copy has the same one (control).
  const Mesh& m0 = starter()[0].mesh;
  Mesh stretched = m0;
  for (auto& v : stretched.vertices) v = v.cwiseProduct(Eigen::Vector3f(1.7f, 0.6f, 2.5f));
  const auto d0 = shape_descriptor(m0), ds = shape_descriptor(stretched);
  double control = 0;
  for (int k = 0; k < 19; ++k) control = std::max(control, std::abs(d0[k] - ds[k]));
  EXPECT_LT(control, 1e-6);
  std::vector<std::array<double, 19>> d;
  for (const auto& t : starter()) d.push_back(shape_descriptor(t.mesh));
  double closest = 1e9;
  std::string pair;
  for (std::size_t i = 0; i < d.size(); ++i)
    for (std::size_t j = i + 1; j < d.size(); ++j) {
      double s = 0;
      for (int k = 0; k < 19; ++k) s += (d[i][k] - d[j][k]) * (d[i][k] - d[j][k]);
      if (std::sqrt(s) < closest) {
        closest = std::sqrt(s);
        pair = starter()[i].entry.code + " / " + starter()[j].entry.code;
      }
    }
  // Measured closest pair ~4e-3 (two xing shi variants); moments of a unit box are O(0.01-0.1).
  EXPECT_GT(closest, 1e-3) << pair;
}

TEST(Starter, AsymmetricUnderMirrorsAndHalfTurn) {
  // Controls: a symmetric ellipsoid and a boxy superquadric match their mirror images exactly.
  for (const Mesh& sym : {shapes::to_mesh(shapes::ellipsoid({0, 0, 0.5}, {0.3, 0.2, 0.5}, 12, 24)),
                          shapes::to_mesh(shapes::superquadric({{0.3, 0.2, 0.5}, 0.3, 0.3, 16, 32, {}}))}) {
    const MirrorMismatch s = mirror_mismatch(sym, 0.01);
    EXPECT_LT(s.mirror_x, 1e-3);
    EXPECT_LT(s.mirror_y, 1e-3);
    EXPECT_LT(s.half_turn_z, 1e-3);
  }
  // Every template: at least 2 % of its surface is more than ~1 % of its size away from each of
  // its mirror images (measured minimum 3 %: a tile end's off-centre nail cap).
  for (const auto& t : starter()) {
    const MirrorMismatch s = mirror_mismatch(t.mesh, 0.01 * t.entry.nominal_size_m);
    EXPECT_GT(s.mirror_x, 0.02) << t.entry.code;
    EXPECT_GT(s.mirror_y, 0.02) << t.entry.code;
    EXPECT_GT(s.half_turn_z, 0.02) << t.entry.code;
  }
}

TEST(Starter, WrittenLibraryValidatesAndIsByteIdentical) {
  test::TempDir dir;
  const Library lib = write_starter_library(dir / "a");
  EXPECT_EQ(lib.entries.size(), 105u);
  const ValidationReport rep = validate_library(dir / "a");
  EXPECT_TRUE(rep.ok()) << (rep.issues.empty() ? "" : rep.issues[0].message);
  EXPECT_EQ(rep.entries_checked, 105u);
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    write_starter_library(dir / "b");
  }
  EXPECT_EQ(read_file(dir / "a" / kCatalogueFile), read_file(dir / "b" / kCatalogueFile));
  const Library back = load_library(dir / "a");
  const Mesh m = load_mesh(back, back.entries[7]);
  EXPECT_TRUE(same_mesh(m, starter()[7].mesh));  // PLY float round trip is exact
  EXPECT_THROW(write_starter_library(dir / "a"), UsageError);  // refuses a non-empty folder
}

TEST(Starter, OpenLibraryMaterialisesTheCacheOnce) {
  test::TempDir dir;
  ::setenv("JISHOU_CACHE_DIR", (dir / "cache").c_str(), 1);
  EXPECT_EQ(starter_cache_dir(), dir / "cache" / kStarterVersion);
  const Library a = starter_library();
  EXPECT_EQ(a.entries.size(), 105u);
  EXPECT_EQ(a.dir, starter_cache_dir());
  const auto stamp = fs::last_write_time(starter_cache_dir() / kCatalogueFile);
  const Library b = starter_library();  // reuses the cache
  EXPECT_EQ(fs::last_write_time(starter_cache_dir() / kCatalogueFile), stamp);
  EXPECT_EQ(b.entries.size(), 105u);
  int entries = 0;  // no temp folders left behind
  for (const auto& e : fs::directory_iterator(dir / "cache")) {
    ++entries;
    EXPECT_EQ(e.path().filename(), kStarterVersion);
  }
  EXPECT_EQ(entries, 1);
  // A damaged cache is rebuilt.
  test::write_bytes(starter_cache_dir() / kCatalogueFile, "{ broken");
  const Library c = starter_library();
  EXPECT_EQ(c.entries.size(), 105u);
  EXPECT_TRUE(validate_library(starter_cache_dir()).ok());
  // With a folder, that library is opened.
  EXPECT_EQ(load_library(starter_cache_dir()).entries.size(), 105u);
  ::unsetenv("JISHOU_CACHE_DIR");
}
