// Tests of the shared utilities: atomic files, counter-based random streams, the cloud frame.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>

#include "engine/cloud.hpp"
#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "library/random.hpp"
#include "tests/test_support.hpp"

using namespace jishou;

TEST(AtomicFile, WritesAndReplacesWithoutLeavingTemps) {
  test::TempDir dir;
  const auto p = dir / "sub/out.txt";
  write_text_atomic(p, "first");
  EXPECT_EQ(read_file(p), "first");
  write_text_atomic(p, "second");
  EXPECT_EQ(read_file(p), "second");
  int files = 0;
  for (auto& e : std::filesystem::directory_iterator(p.parent_path())) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(AtomicFile, ExceptionKeepsOldContent) {
  test::TempDir dir;
  const auto p = dir / "keep.txt";
  write_text_atomic(p, "old");
  EXPECT_THROW(write_file_atomic(p, [](std::ostream& o) { o << "half"; throw std::runtime_error("boom"); }),
               std::runtime_error);
  EXPECT_EQ(read_file(p), "old");
  int files = 0;
  for (auto& e : std::filesystem::directory_iterator(dir.path())) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(AtomicFile, MissingFileIsMissingInput) {
  try {
    read_file("/nonexistent/file.ply");
    FAIL();
  } catch (const MissingInput& e) {
    EXPECT_EQ(e.code(), ExitCode::no_input);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/file.ply"), std::string::npos);
  }
}

TEST(CounterRng, SameSeedSameStreamAndDistinctStreams) {
  CounterRng a(42, 7), b(42, 7), c(42, 8);
  std::set<std::uint64_t> seen;
  for (int i = 0; i < 1000; ++i) {
    const auto x = a.next_u64();
    EXPECT_EQ(x, b.next_u64());
    seen.insert(x);
    seen.insert(c.next_u64());
  }
  EXPECT_EQ(seen.size(), 2000u);
}

TEST(CounterRng, UniformAndNormalMoments) {
  CounterRng r(1, 0);
  const int n = 200000;
  double s = 0, s2 = 0, g = 0, g2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    s += u;
    s2 += u * u;
    const double z = r.normal();
    g += z;
    g2 += z * z;
  }
  // Standard error of the mean: sqrt(1/12/n) = 6.5e-4 for U(0,1), 2.2e-3 for N(0,1); allow 5 sigma.
  EXPECT_NEAR(s / n, 0.5, 5 * 6.5e-4);
  EXPECT_NEAR(s2 / n - (s / n) * (s / n), 1.0 / 12, 1e-3);
  EXPECT_NEAR(g / n, 0.0, 5 * 2.2e-3);
  EXPECT_NEAR(g2 / n, 1.0, 5 * 3.2e-3);  // var of z^2 is 2: se = sqrt(2/n)
  for (int i = 0; i < 1000; ++i) EXPECT_LT(r.below(7), 7u);
}

// draw_zyx draws z, then y, then x: the third, second and first draws of the stream, whatever
// the compiler (the order GCC gave the three-argument constructor calls it replaced).
TEST(CounterRng, DrawZyxIsSequencedZThenYThenX) {
  CounterRng a(5, 3), b(5, 3);
  const double first = a.uniform(), second = a.uniform(), third = a.uniform();
  const auto d = draw_zyx([&] { return b.uniform(); });
  EXPECT_EQ(d[0], third);
  EXPECT_EQ(d[1], second);
  EXPECT_EQ(d[2], first);
  EXPECT_EQ(a.uniform(), b.uniform());  // both streams advanced by three
}

// A shared fixture is made once and then found by every later call; a failed one keeps nothing
// and says why; a stale half-made folder of a dead process is cleared.
TEST(SharedFixture, MadeOnceReusedAndAFailureKeepsNothing) {
  test::TempDir t;
  const std::string root = (t / "fixtures").string();
  ::setenv("JISHOU_TEST_FIXTURES", root.c_str(), 1);
  int calls = 0;
  const auto make = [&](const std::filesystem::path& d) {
    ++calls;
    write_text_atomic(d / "x.txt", "made");
    return std::string();
  };
  std::filesystem::create_directories(t / "fixtures/unit.making.999999");
  const auto a = test::shared_fixture("unit", make), b = test::shared_fixture("unit", make);
  EXPECT_EQ(a.error, "");
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(a.dir, b.dir);
  EXPECT_EQ(read_file(a.dir / "x.txt"), "made");
  EXPECT_FALSE(std::filesystem::exists(t / "fixtures/unit.making.999999"));
  const auto bad = test::shared_fixture("broken", [](const std::filesystem::path& d) {
    write_text_atomic(d / "half.txt", "half");
    return std::string("synth failed");
  });
  ::unsetenv("JISHOU_TEST_FIXTURES");
  EXPECT_NE(bad.error.find("synth failed"), std::string::npos) << bad.error;
  EXPECT_FALSE(std::filesystem::exists(bad.dir));
  std::size_t entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(root)) entries += e.is_directory();
  EXPECT_EQ(entries, 1u) << "only the made fixture stays";
}

TEST(Cloud, SurveyOffsetKeepsSubMillimetreGeometry) {
  Cloud c;
  c.origin = {500000.0, 4400000.0, 50.0};
  c.points = {{0.0f, 0.0f, 0.0f}, {1.2345f, -2.5f, 0.75f}};
  const Eigen::Vector3d before = c.point(1) - c.point(0);
  c.recentre();
  EXPECT_NEAR((c.point(1) - c.point(0) - before).norm(), 0.0, 1e-6);
  EXPECT_NEAR(c.point(0).x(), 500000.0, 1e-6);
  const auto [lo, hi] = c.bounds();
  EXPECT_NEAR(hi.y(), 4400000.0, 1e-6);
  EXPECT_NEAR(lo.y(), 4400000.0 - 2.5, 1e-6);
}
