// OpenCL kernels vs the oneTBB CPU path (their oracle): FPFH, feature correspondences, hypothesis
// scoring, the distance field, kernel builds, device choice and thread-count invariance on PoCL.
// Without an OpenCL platform the OpenCL tests fail when CI is set and skip (with a message) otherwise.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "engine/feature_match.hpp"
#include "engine/features.hpp"
#include "engine/kdtree.hpp"
#include "engine/robust_loss.hpp"
#include "engine/sac_ia.hpp"
#include "engine/backend_choice.hpp"
#include "kernels/cl_sources.hpp"
#include "engine/distance_field.hpp"
#include "engine/opencl_backend.hpp"
#include "kernels/opencl_runtime.hpp"
#include "library/cache_dir.hpp"
#include "synth/starter_library.hpp"
#include "tests/kernels_data.hpp"
#include "tests/test_support.hpp"

extern char** environ;

namespace jishou {
namespace {

namespace fs = std::filesystem;
using test::FeatureScene;
using test::synthetic_shape;
// Read before main (before any test calls prepare_environment).
const bool kPoclCachePreset = std::getenv("POCL_CACHE_DIR") != nullptr;

bool have_opencl() {
  static const bool any = !cl::list_devices().empty();
  return any;
}

// Fails in CI (CI set and not "false"), skips locally, when no OpenCL platform is installed.
#define REQUIRE_OPENCL()                                                                              \
  do {                                                                                                \
    if (!have_opencl()) {                                                                             \
      const char* ci = std::getenv("CI");                                                             \
      if (ci && *ci && std::string(ci) != "false" && std::string(ci) != "0")                          \
        FAIL() << "no OpenCL platform found, and CI is set: install pocl-opencl-icd (scripts/setup.sh)"; \
      GTEST_SKIP() << "no OpenCL platform found (install pocl-opencl-icd); OpenCL tests skipped locally"; \
    }                                                                                                 \
  } while (0)

std::unique_ptr<ComputeBackend> backend_for(BackendKind kind) {
  return kind == BackendKind::cpu ? make_cpu_backend() : make_backend(kind);
}

// ---------------------------------------------------------------- kernel sources and builds

TEST(KernelBuild, EmbeddedSourcesMatchTheFiles) {
  // __FILE__ is absolute under CMake + Ninja: tests/ sits beside kernels/.
  const fs::path dir = fs::path(__FILE__).parent_path().parent_path() / "kernels" / "cl";
  ASSERT_TRUE(fs::is_directory(dir)) << dir;
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".cl") {
      ++files;
      std::ifstream in(e.path(), std::ios::binary);
      std::stringstream ss;
      ss << in.rdbuf();
      EXPECT_EQ(cl::embedded_source(e.path().filename().string()), ss.str()) << e.path();
    }
  EXPECT_EQ(files, cl::embedded_sources().size());
  EXPECT_GE(files, 3u);
  EXPECT_THROW(cl::embedded_source("nope.cl"), UsageError);
}

TEST(KernelBuild, EveryKernelSourceBuildsOnTheDevice) {
  REQUIRE_OPENCL();
  cl::Device& d = cl::Device::shared();
  for (const auto& s : cl::embedded_sources()) {
    EXPECT_NO_THROW(d.build(s.name, s.text)) << s.name;
    EXPECT_NO_THROW(d.build(s.name, s.text, "-DMAX_K=8 -DSCORE_WG=32")) << s.name;
  }
  // The backend builds its three programs and finds every kernel in them.
  EXPECT_NO_THROW({
    OpenClBackend b;
    (void)b;
  });
  for (const auto& [file, kernel] : {std::pair{"fpfh.cl", "spfh"}, {"fpfh.cl", "fpfh_sum"}, {"match.cl", "knn_match"}}) {
    EXPECT_NO_THROW(cl::Kernel(d.program(file), kernel)) << kernel;
  }
}

TEST(KernelBuild, BrokenSourceThrowsWithTheBuildLog) {
  REQUIRE_OPENCL();
  cl::Device& d = cl::Device::shared();
  const std::string broken = "__kernel void broken(__global float* x) { x[0] = undeclared_name + ; }\n";
  try {
    d.build("broken.cl", broken);
    FAIL() << "a broken kernel built";
  } catch (const cl::KernelBuildError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("broken.cl"), std::string::npos) << msg;
    EXPECT_NE(msg.find(d.info().name), std::string::npos) << msg;
    EXPECT_FALSE(e.log().empty());
    EXPECT_NE(msg.find(e.log()), std::string::npos) << "the message carries the full log";
    EXPECT_NE(e.log().find("undeclared_name"), std::string::npos) << e.log();
    const Error& base = e;  // a jishou::Error: the CLI maps it to an exit code
    EXPECT_EQ(base.code(), ExitCode::internal);
  }
}

// ---------------------------------------------------------------- environment and devices

TEST(OpenClRuntime, EnvironmentForPocl) {
  cl::prepare_environment();
  const char* threads = std::getenv("POCL_MAX_PTHREAD_COUNT");
  ASSERT_NE(threads, nullptr);
  EXPECT_GE(std::atoi(threads), 1);
  const char* cache = std::getenv("POCL_CACHE_DIR");
  ASSERT_NE(cache, nullptr);
  EXPECT_TRUE(fs::is_directory(cache)) << cache;
  EXPECT_NE(std::string(cache).find("jishou-pocl-"), std::string::npos) << cache;
  // Outside Slurm, unless the caller chose one, the cache persists in the user's cache folder
  // (programs are built once, not in every process).
  if (!kPoclCachePreset && !std::getenv("SLURM_JOB_ID")) {
    EXPECT_EQ(fs::path(cache).parent_path(), cache_root()) << cache;
  }
}

TEST(OpenClRuntime, DeviceChoice) {
  EXPECT_THROW(cl::choose_device({}, ""), cl::NoDeviceError);
  REQUIRE_OPENCL();
  const auto devices = cl::list_devices();
  const auto& first = devices.front();
  EXPECT_EQ(cl::choose_device(devices, "0:0").name, devices[0].name);
  EXPECT_EQ(cl::choose_device(devices, fmt::format("{}:{}", first.platform, first.device)).device_id, first.device_id);
  // A case-insensitive name substring (the first 5 letters of the platform name, upper-cased).
  std::string sub = first.platform_name.substr(0, 5);
  for (auto& c : sub) c = char(std::toupper(static_cast<unsigned char>(c)));
  EXPECT_EQ(cl::choose_device(devices, sub).platform_id, first.platform_id);
  EXPECT_THROW(cl::choose_device(devices, "9:9"), cl::NoDeviceError);
  EXPECT_THROW(cl::choose_device(devices, "no-such-device-xyz"), cl::NoDeviceError);
  for (const auto& d : devices) {
    EXPECT_FALSE(d.name.empty());
    EXPECT_GE(d.compute_units, 1u);
    EXPECT_GT(d.global_memory, 0u);
    EXPECT_NE(d.opencl_c_version.find("OpenCL C"), std::string::npos) << d.opencl_c_version;
  }
}

TEST(Backend, ParseAndNames) {
  EXPECT_EQ(parse_backend("cpu"), BackendKind::cpu);
  EXPECT_EQ(parse_backend("opencl"), BackendKind::opencl);
  EXPECT_EQ(parse_backend("auto"), BackendKind::automatic);
  try {
    parse_backend("gpu");
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("gpu"), std::string::npos);
  }
  EXPECT_STREQ(backend_name(BackendKind::automatic), "auto");
  EXPECT_EQ(make_cpu_backend()->name(), "cpu");
}

TEST(Backend, AutoCrossesOverAtTheThresholds) {
  REQUIRE_OPENCL();
  const auto scan = synthetic_shape(2000, 61);
  const KdTree tree(scan);
  const auto pts = synthetic_shape(50, 62);
  SacIaSettings s;
  s.huber_delta = 0.04;
  s.penalty_cap = 0.12;
  s.max_hypotheses = 1000;  // 50 points × 1000 poses = 5e4 expected lookups
  AutoThresholds t{};
  t.fpfh_points = t.match_pairs = t.score_lookups = 50001;
  const auto cpu_side = make_backend(BackendKind::automatic, t);
  EXPECT_NE(cpu_side->name().find("auto"), std::string::npos);
  EXPECT_EQ(cpu_side->make_scorer(tree, pts, s)->distance_error(), 0.0) << "below the threshold: the exact CPU scorer";
  t.score_lookups = 50000;
  const auto cl_side = make_backend(BackendKind::automatic, t);
  EXPECT_GT(cl_side->make_scorer(tree, pts, s)->distance_error(), 0.0) << "at the threshold: the device's field";
  EXPECT_NE(make_backend(BackendKind::opencl)->name().find("opencl"), std::string::npos);
  const auto d = default_auto_thresholds();
  EXPECT_GT(d.fpfh_points, 0u);
  EXPECT_GT(d.match_pairs, 0u);
  EXPECT_GT(d.score_lookups, 0u);
}

TEST(Cli, DevicesJson) {
  const auto r = test::run_cli("devices --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j.contains("platforms"));
  std::size_t devices = 0;
  for (const auto& p : j["platforms"]) {
    EXPECT_TRUE(p.contains("name"));
    for (const auto& d : p["devices"]) {
      ++devices;
      EXPECT_GE(d["compute_units"].get<int>(), 1);
      EXPECT_GT(d["global_memory_bytes"].get<std::uint64_t>(), 0u);
      EXPECT_TRUE(d.contains("opencl_c_version"));
    }
  }
  EXPECT_EQ(devices, cl::list_devices().size());
  const auto text = test::run_cli("devices");
  EXPECT_EQ(text.exit_code, 0) << text.err;
  if (devices > 0) {
    EXPECT_NE(text.out.find(cl::list_devices()[0].name), std::string::npos) << text.out;
  }
}

TEST(Cli, DevicesWithoutAnyPlatform) {
  // The ICD loader of the child reads no vendor file: no platform at all.
  const test::TempDir empty;
  ::setenv("OCL_ICD_VENDORS", empty.path().c_str(), 1);
  const auto r = test::run_cli("devices --json");
  const auto text = test::run_cli("devices");
  ::unsetenv("OCL_ICD_VENDORS");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(nlohmann::json::parse(r.out)["platforms"].empty()) << r.out;
  EXPECT_EQ(text.exit_code, 0);
  EXPECT_NE(text.out.find("no OpenCL platform"), std::string::npos) << text.out;
}

// ---------------------------------------------------------------- parity, over backends

class BackendParity : public ::testing::TestWithParam<BackendKind> {
 protected:
  void SetUp() override {
    if (GetParam() != BackendKind::cpu) REQUIRE_OPENCL();
  }
};

// For bins: distance, in bins, of a feature value from the nearest bin boundary.
double boundary_distance(float x, float lo, float hi) {
  const double t = (double(x) - lo) / (double(hi) - lo) * 11.0;
  return std::abs(t - std::round(t));
}

TEST_P(BackendParity, Fpfh) {
  const FeatureScene scene(synthetic_shape(4000, 7));
  FpfhSettings fs;
  fs.radius = 0.08;
  fs.max_neighbours = 48;
  // Every other point is a query, plus a repeated one.
  std::vector<std::uint32_t> query;
  for (std::uint32_t i = 0; i < scene.points.size(); i += 2) query.push_back(i);
  query.push_back(10);
  const auto want = compute_fpfh(scene.points, scene.normals, scene.tree, query, fs);
  const auto got = backend_for(GetParam())->compute_fpfh(scene.points, scene.normals, scene.tree, query, fs);
  ASSERT_EQ(got.size(), want.size());
  // Points whose SPFH may legitimately bin one θ differently: θ within 2e-5 bins of a boundary.
  // The kernel repeats the CPU's float operations (no fma, correctly rounded / and sqrt), except
  // atan2, allowed 6 ulp by OpenCL (≈1.5e-6 rad, 2.6e-6 bins) plus the rounding of the bin
  // coordinate itself (≈1e-6 bins at 11): 2e-5 bins covers both with margin.
  const NeighbourLists nb = fpfh_neighbours(scene.points, scene.tree, fs);
  std::vector<char> unsafe(scene.points.size(), 0);
  for (std::size_t i = 0; i < scene.points.size(); ++i)
    for (std::uint32_t j = nb.start[i]; j < nb.start[i + 1]; ++j) {
      const auto f = pair_features(scene.points[i], scene.normals[i], scene.points[nb.index[j]], scene.normals[nb.index[j]]);
      if (boundary_distance(f.x(), -float(M_PI), float(M_PI)) < 2e-5) unsafe[i] = 1;
    }
  std::size_t compared = 0, skipped = 0, exact = 0;
  for (std::size_t q = 0; q < query.size(); ++q) {
    const std::uint32_t i = query[q];
    bool bad = unsafe[i];
    for (std::uint32_t j = nb.start[i]; j < nb.start[i + 1]; ++j) bad = bad || unsafe[nb.index[j]];
    if (bad && GetParam() != BackendKind::cpu) {
      ++skipped;
      continue;
    }
    ++compared;
    exact += got[q] == want[q];
    // 1e-4 relative per bin, floor 1e-5 for empty bins (bins are on a 0..100 scale).
    for (int b = 0; b < 33; ++b)
      ASSERT_NEAR(got[q][b], want[q][b], 1e-4 * std::abs(want[q][b]) + 1e-5) << "query " << q << " bin " << b;
  }
  EXPECT_LE(skipped, query.size() / 10) << "too many near-boundary histograms for a meaningful check";
  EXPECT_GE(compared, query.size() * 9 / 10);
  // Non-trivial features: blocks sum to 100.
  float s = 0;
  for (int b = 0; b < 11; ++b) s += got[0][b];
  EXPECT_NEAR(s, 100.0f, 1e-3f);
  std::cout << backend_name(GetParam()) << ": " << exact << " of " << compared << " compared histograms bit-identical, "
            << skipped << " near a θ bin boundary not compared\n";
}

TEST_P(BackendParity, FeatureCorrespondences) {
  const FeatureScene a(synthetic_shape(2500, 11)), b(synthetic_shape(1500, 12));
  FpfhSettings fs;
  fs.radius = 0.08;
  const auto queries = compute_fpfh(a.points, a.normals, a.tree, a.all(), fs);
  auto targets = compute_fpfh(b.points, b.normals, b.tree, b.all(), fs);
  // Exact duplicates: ties that must go to the smaller index.
  for (std::size_t i = 0; i < 4; ++i) targets.push_back(targets[i * 37]);
  const std::size_t k = 4;
  const FeatureMatches want = match_features(queries, targets, k);
  const FeatureMatches got = backend_for(GetParam())->match_features(queries, targets, k);
  ASSERT_EQ(got.k, k);
  ASSERT_EQ(got.target.size(), queries.size() * k);
  std::size_t agree = 0, near_ties = 0;
  for (std::size_t q = 0; q < queries.size(); ++q)
    for (std::size_t j = 0; j < k; ++j) {
      const std::size_t e = q * k + j;
      // The reported distance is the true one (double recomputation; float sum of 33 terms ≤ 100²).
      double d = 0;
      for (int c = 0; c < 33; ++c) {
        const double diff = double(queries[q][c]) - double(targets[got.target[e]][c]);
        d += diff * diff;
      }
      ASSERT_NEAR(got.sq_dist[e], d, 1e-5 * d + 1e-3) << q;
      if (j > 0) {
        ASSERT_LE(got.sq_dist[e - 1], got.sq_dist[e]);
      }
      if (got.target[e] == want.target[e]) {
        ++agree;
      } else {
        // Only at (near-)ties: the same rank holds the same distance.
        ++near_ties;
        EXPECT_NEAR(got.sq_dist[e], want.sq_dist[e], 1e-5 * want.sq_dist[e] + 1e-3) << "query " << q << " rank " << j;
      }
      // Ties by the smaller index.
      if (j > 0 && got.sq_dist[e - 1] == got.sq_dist[e] && GetParam() != BackendKind::cpu) {
        EXPECT_LT(got.target[e - 1], got.target[e]);
      }
    }
  EXPECT_GE(double(agree), 0.99 * double(got.target.size())) << near_ties << " near-tie differences";
  std::cout << backend_name(GetParam()) << ": " << agree << " of " << got.target.size() << " correspondences agree, "
            << near_ties << " differ at ties\n";
}

TEST_P(BackendParity, HypothesisScores) {
  const auto scan = synthetic_shape(20000, 21);
  const KdTree tree(scan);
  const auto pts = synthetic_shape(300, 22);
  SacIaSettings s;
  // The pipeline's proportions: δ = inlier = the feature voxel ≈ size / 25, cap = 3 voxels.
  s.huber_delta = 0.04;
  s.penalty_cap = 0.12;
  s.inlier_distance = 0.04;
  std::vector<Similarity> poses;
  for (std::uint64_t h = 0; h < 96; ++h) {
    CounterRng r(5, h);
    const double mag = h < 64 ? 0.1 : 0.6;  // near poses, then far ones
    const Eigen::Vector3d axis = Eigen::Vector3d(draw_zyx([&] { return r.normal(); }).data()).normalized();
    const double angle = mag * 3 * (r.uniform() - 0.5);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    const Eigen::Vector3d t = mag * Eigen::Vector3d(draw_zyx([&] { return r.uniform() - 0.5; }).data());
    poses.push_back(Similarity::from_rotation_scale(R, 0.95 + 0.1 * r.uniform(), t));
  }
  poses.push_back(Similarity{});  // the identity: most points near the surface
  const auto scorer = backend_for(GetParam())->make_scorer(tree, pts, s);
  const auto got = scorer->score(poses);
  ASSERT_EQ(got.size(), poses.size());
  const double e = scorer->distance_error();
  if (GetParam() == BackendKind::cpu) EXPECT_EQ(e, 0.0);
  else EXPECT_LE(e, kScoreFieldErrorOfDelta * s.huber_delta + 1e-9);
  const double n = double(pts.size());
  for (std::size_t h = 0; h < poses.size(); ++h) {
    const Hypothesis exact = score_pose(poses[h], ScoreSet{pts, &tree}, s);
    const double want_sum = exact.penalty * n;
    // Huber is δ-Lipschitz and the cap 1-Lipschitz: each point's penalty moves ≤ δ·e. Float
    // accumulation on the device: ≤ (n/64 + 6 + 4)·2⁻²⁴ relative, bounded here by 1e-5.
    const double tol = n * s.huber_delta * (e + 1e-6) + 1e-5 * want_sum + 1e-12;
    EXPECT_NEAR(got[h].penalty_sum, want_sum, tol) << "pose " << h;
    // The inlier count can differ only for points whose exact distance is within e of the threshold.
    std::size_t borderline = 0;
    const Eigen::Matrix3f L = poses[h].linear().cast<float>();
    const Eigen::Vector3f t = poses[h].t.cast<float>();
    for (const auto& p : pts) {
      const double d = std::sqrt(double(tree.nearest(L * p + t).second));
      borderline += std::abs(d - s.inlier_distance) <= e + 1e-6;
    }
    EXPECT_LE(std::abs(double(got[h].agree) - exact.agreement * n), double(borderline) + 1e-6) << "pose " << h;
  }
  EXPECT_GT(got.back().agree, pts.size() * 9 / 10) << "the identity pose fits";
  double worst = 0;
  for (std::size_t h = 0; h < poses.size(); ++h)
    worst = std::max(worst, std::abs(got[h].penalty_sum - score_pose(poses[h], ScoreSet{pts, &tree}, s).penalty * n) / (n * s.huber_delta * s.huber_delta));
  std::cout << backend_name(GetParam()) << ": distance error bound " << e << " m, worst |Δ penalty sum| / (n·δ²) = " << worst << "\n";
}

INSTANTIATE_TEST_SUITE_P(Backends, BackendParity, ::testing::Values(BackendKind::cpu, BackendKind::opencl),
                         [](const auto& p) { return std::string(backend_name(p.param)); });

// ---------------------------------------------------------------- kernels directly

TEST(OpenClKernels, MatchTiesGoToTheSmallerIndex) {
  REQUIRE_OPENCL();
  OpenClBackend b;
  std::vector<Fpfh> targets(150);  // more than two 64-target tiles, all equal but #100
  for (auto& t : targets) t.fill(1.0f);
  targets[100].fill(2.0f);
  std::vector<Fpfh> queries(70);
  for (auto& q : queries) q.fill(1.0f);
  queries[69].fill(2.0f);
  const auto m = b.match_features(queries, targets, 5);
  for (std::size_t q = 0; q < 69; ++q)
    for (std::size_t j = 0; j < 5; ++j) {
      EXPECT_EQ(m.target[q * 5 + j], j);
      EXPECT_EQ(m.sq_dist[q * 5 + j], 0.0f);
    }
  EXPECT_EQ(m.target[69 * 5], 100u);
  EXPECT_EQ(m.target[69 * 5 + 1], 0u);
  EXPECT_EQ(m.sq_dist[69 * 5 + 1], 33.0f);
  // k beyond the targets is clamped, beyond max_k refused.
  EXPECT_EQ(b.match_features(queries, std::span(targets).first(3), 8).k, 3u);
  EXPECT_THROW(b.match_features(queries, targets, OpenClBackend::max_k + 1), UsageError);
  EXPECT_TRUE(b.match_features({}, targets, 4).target.empty());
}

TEST(OpenClKernels, FpfhInputErrors) {
  REQUIRE_OPENCL();
  OpenClBackend b;
  const FeatureScene scene(synthetic_shape(100, 3));
  std::vector<std::uint32_t> bad_query = {0, 100};
  EXPECT_THROW(b.compute_fpfh(scene.points, scene.normals, scene.tree, bad_query, {}), UsageError);
  EXPECT_THROW(b.compute_fpfh(scene.points, std::span(scene.normals).first(50), scene.tree, scene.all(), {}), UsageError);
  EXPECT_TRUE(b.compute_fpfh(scene.points, scene.normals, scene.tree, {}, {}).empty());
  // An isolated point has no neighbour: all zeros, as on the CPU.
  std::vector<Eigen::Vector3f> lone = scene.points;
  lone.push_back(Eigen::Vector3f(50, 50, 50));
  std::vector<Eigen::Vector3f> lone_n = scene.normals;
  lone_n.push_back(Eigen::Vector3f::UnitZ());
  const KdTree lone_tree(lone);
  const std::vector<std::uint32_t> last = {std::uint32_t(lone.size() - 1)};
  const auto f = b.compute_fpfh(lone, lone_n, lone_tree, last, {});
  for (float v : f[0]) EXPECT_EQ(v, 0.0f);
}

TEST(DistanceField, NodesAreExactAndLookupsWithinTheBound) {
  const auto scan = synthetic_shape(5000, 31);
  const KdTree tree(scan);
  DistanceFieldSettings fs;
  fs.cap = 0.04;
  fs.max_error = 0.004;
  const DistanceField field(tree, fs);
  EXPECT_NEAR(field.error_bound(), 0.004, 1e-6);
  EXPECT_LT(field.kd_queries(), field.values().size()) << "far blocks are proven capped without per-node queries";
  const auto& dm = field.dims();
  const auto node = [&](int i, int j, int k) {
    return Eigen::Vector3f(field.origin().x() + float(double(i) * field.cell()),
                           field.origin().y() + float(double(j) * field.cell()),
                           field.origin().z() + float(double(k) * field.cell()));
  };
  CounterRng r(1, 1);
  for (int t = 0; t < 3000; ++t) {
    const int i = int(r.below(std::uint64_t(dm.x()))), j = int(r.below(std::uint64_t(dm.y()))),
              k = int(r.below(std::uint64_t(dm.z())));
    const float exact = std::min(std::sqrt(tree.nearest(node(i, j, k)).second), float(fs.cap));
    // Node positions differ from the build's by float rounding only (≪ 1e-6 m here).
    ASSERT_NEAR(field.values()[(std::size_t(k) * dm.y() + j) * dm.x() + i], exact, 1e-6) << i << " " << j << " " << k;
  }
  // Random queries across and beyond the box: within e (+ float slack) of the capped distance.
  for (int t = 0; t < 20000; ++t) {
    const auto u = draw_zyx([&] { return r.uniform(); });
    const Eigen::Vector3f q(float(-0.6 + 1.2 * u[0]), float(-0.5 + 1.2 * u[1]), float(-0.2 + 1.1 * u[2]));
    const float exact = std::min(std::sqrt(tree.nearest(q).second), float(fs.cap));
    ASSERT_NEAR(field.lookup(q), exact, field.error_bound() + 1e-6) << q.transpose();
  }
  EXPECT_EQ(field.lookup(Eigen::Vector3f(100, 0, 0)), float(fs.cap));
}

TEST(DistanceField, BadSettingsAndEmptyScan) {
  const auto scan = synthetic_shape(100, 1);
  const KdTree tree(scan);
  DistanceFieldSettings fs;
  fs.max_error = 0;
  EXPECT_THROW(DistanceField(tree, fs), UsageError);
  fs.max_error = NAN;
  EXPECT_THROW(DistanceField(tree, fs), UsageError);
  fs = {};
  fs.cap = -1;
  EXPECT_THROW(DistanceField(tree, fs), UsageError);
  const KdTree empty(std::span<const Eigen::Vector3f>{});
  EXPECT_THROW(DistanceField(empty, DistanceFieldSettings{}), UsageError);
  // A tiny node budget grows the cell (and the bound with it) instead of failing.
  fs = {};
  fs.max_nodes = 4096;
  const DistanceField coarse(tree, fs);
  EXPECT_LE(coarse.values().size(), 4096u);
  EXPECT_GT(coarse.error_bound(), fs.max_error);
}

TEST(OpenClKernels, ScoresMatchTheHostReferenceOfTheSameField) {
  REQUIRE_OPENCL();
  const auto scan = synthetic_shape(10000, 41);
  const KdTree tree(scan);
  DistanceFieldSettings fs;
  fs.cap = 0.03;
  fs.max_error = 0.0025;
  const DistanceField field(tree, fs);
  const auto pts = synthetic_shape(333, 42);  // not a multiple of the work-group size
  SacIaSettings s;
  s.huber_delta = 0.01;
  s.inlier_distance = 0.01;
  std::vector<Similarity> poses;
  for (std::uint64_t h = 0; h < 40; ++h) {
    CounterRng r(9, h);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.2 * (r.uniform() - 0.5), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    poses.push_back(Similarity::from_rotation_scale(R, 1.0, 0.04 * Eigen::Vector3d(draw_zyx([&] { return r.normal(); }).data())));
  }
  const auto got = OpenClBackend().score_hypotheses(poses, pts, field, s);
  const float in2 = float(s.inlier_distance * s.inlier_distance);
  for (std::size_t h = 0; h < poses.size(); ++h) {
    // The kernel's transform, operation for operation.
    const Eigen::Matrix3d Ld = poses[h].linear();
    float T[12];
    for (int a = 0; a < 3; ++a) {
      for (int c = 0; c < 3; ++c) T[a * 4 + c] = float(Ld(a, c));
      T[a * 4 + 3] = float(poses[h].t(a));
    }
    double sum = 0;
    std::uint32_t agree = 0;
    for (const auto& p : pts) {
      const Eigen::Vector3f q(((T[0] * p.x() + T[1] * p.y()) + T[2] * p.z()) + T[3],
                              ((T[4] * p.x() + T[5] * p.y()) + T[6] * p.z()) + T[7],
                              ((T[8] * p.x() + T[9] * p.y()) + T[10] * p.z()) + T[11]);
      const float d = field.lookup(q);
      agree += d * d <= in2;
      sum += huber(d, s.huber_delta);
    }
    // Same per-point distances; the device sums float Huber terms (≤ 2 ulp each) over 333/64 + 6
    // levels: (6 + 6 + 2)·2⁻²⁴ ≈ 8.3e-7 relative, doubled.
    EXPECT_NEAR(got[h].penalty_sum, sum, 1.7e-6 * sum + 1e-12) << h;
    EXPECT_EQ(got[h].agree, agree) << h;
  }
}

// ---------------------------------------------------------------- determinism and threads

// Fixed problem through all three kernels; the bytes of the results.
std::string kernel_outputs() {
  const FeatureScene scene(synthetic_shape(3000, 51));
  OpenClBackend b;
  FpfhSettings fs;
  fs.radius = 0.08;
  const auto f = b.compute_fpfh(scene.points, scene.normals, scene.tree, scene.all(), fs);
  const auto half = std::span(f).first(1500);
  const auto m = b.match_features(half, std::span(f).subspan(1500), 6);
  DistanceFieldSettings ds;
  ds.cap = 0.03;
  ds.max_error = 0.003;
  const DistanceField field(scene.tree, ds);
  std::vector<Similarity> poses;
  for (int h = 0; h < 200; ++h)
    poses.push_back(Similarity::from_rotation_scale(
        Eigen::AngleAxisd(0.01 * h, Eigen::Vector3d::UnitY()).toRotationMatrix(), 1.0, Eigen::Vector3d(0.001 * h, 0, 0)));
  SacIaSettings s;
  const auto sc = b.score_hypotheses(poses, std::span(scene.points).first(500), field, s);
  std::string bytes;
  const auto put = [&](const void* p, std::size_t n) { bytes.append(static_cast<const char*>(p), n); };
  put(f.data(), f.size() * sizeof(Fpfh));
  put(m.target.data(), m.target.size() * 4);
  put(m.sq_dist.data(), m.sq_dist.size() * 4);
  for (const auto& x : sc) {
    put(&x.penalty_sum, sizeof(double));
    put(&x.agree, 4);
  }
  return bytes;
}

// Repeated launches give the same bytes; with JISHOU_KERNELS_DUMP set (by the thread test
// below) also writes "<compute units>\n<bytes>" there.
TEST(KernelDeterminism, RepeatedLaunchesGiveTheSameBytes) {
  REQUIRE_OPENCL();
  const std::string a = kernel_outputs(), b = kernel_outputs();
  EXPECT_EQ(a, b);
  if (const char* dump = std::getenv("JISHOU_KERNELS_DUMP")) {
    std::ofstream out(dump, std::ios::binary);
    out << cl::Device::shared().info().compute_units << "\n" << a;
  }
}

// Runs the test above in a child process with POCL_MAX_PTHREAD_COUNT=threads; its dump.
std::string child_outputs(int threads, const fs::path& dump) {
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e) {
    const std::string v = *e;
    if (v.rfind("POCL_MAX_PTHREAD_COUNT=", 0) == 0 || v.rfind("JISHOU_KERNELS_DUMP=", 0) == 0 ||
        v.rfind("POCL_CACHE_DIR=", 0) == 0)
      continue;
    env.push_back(v);
  }
  env.push_back("POCL_MAX_PTHREAD_COUNT=" + std::to_string(threads));
  env.push_back("JISHOU_KERNELS_DUMP=" + dump.string());
  std::vector<char*> envp;
  for (auto& v : env) envp.push_back(v.data());
  envp.push_back(nullptr);
  std::string self = fs::read_symlink("/proc/self/exe").string();
  std::string filter = "--gtest_filter=KernelDeterminism.RepeatedLaunchesGiveTheSameBytes";
  char* argv[] = {self.data(), filter.data(), nullptr};
  pid_t pid = 0;
  EXPECT_EQ(posix_spawn(&pid, self.c_str(), nullptr, nullptr, argv, envp.data()), 0);
  int status = 0;
  EXPECT_EQ(waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child with " << threads << " threads failed";
  std::ifstream in(dump, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(KernelDeterminism, SameResultsWithOneAndTwoPoclThreads) {
  REQUIRE_OPENCL();
  const bool pocl = cl::Device::shared().info().platform_name.find("Portable Computing Language") != std::string::npos;
  const test::TempDir tmp;
  const std::string one = child_outputs(1, tmp / "one.bin"), two = child_outputs(2, tmp / "two.bin");
  ASSERT_GT(one.size(), 1000u);
  const auto body = [](const std::string& s) { return s.substr(s.find('\n') + 1); };
  if (pocl) {  // the children honoured POCL_MAX_PTHREAD_COUNT (other devices ignore it)
    ASSERT_EQ(one.substr(0, 2), "1\n");
    ASSERT_EQ(two.substr(0, 2), "2\n");
  }
  EXPECT_TRUE(body(one) == body(two)) << "results differ between 1 and 2 PoCL threads";
}

}  // namespace
}  // namespace jishou
