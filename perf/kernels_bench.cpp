// OpenCL kernels vs the oneTBB CPU path, per stage, at 1k, 10k, 100k and 1M points; prints the
// timings and the ratios (CPU time / OpenCL time: > 1 means OpenCL is faster) after the runs.
//   fpfh:  compute_fpfh of N points (≈20 neighbours each; host neighbour lists included)
//   match: N query descriptors against 1000 template descriptors, k = 4
//   score: N transformed score points (N/300 poses × 300 points) against a 20k-point scan;
//          the distance field (built once per scan) is timed on its own line
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <numbers>
#include <string>

#include "engine/feature_match.hpp"
#include "engine/features.hpp"
#include "engine/kdtree.hpp"
#include "engine/backend_choice.hpp"
#include "engine/opencl_backend.hpp"
#include "kernels/opencl_runtime.hpp"
#include "tests/kernels_data.hpp"

namespace {

using namespace jishou;

// Radius giving ≈20 neighbours on the synthetic shape (≈3 m² of surface).
double fpfh_radius(std::size_t n) { return std::sqrt(20.0 * 3.0 / (std::numbers::pi * double(n))); }

struct Scene {
  test::FeatureScene s;
  FpfhSettings fs;
  std::vector<std::uint32_t> all;
  explicit Scene(std::size_t n) : s(test::synthetic_shape(n, 100 + n)), all(s.all()) {
    fs.radius = fpfh_radius(n);
    fs.max_neighbours = 24;
  }
};

Scene& scene(std::size_t n) {
  static std::map<std::size_t, std::unique_ptr<Scene>> cache;
  auto& p = cache[n];
  if (!p) p = std::make_unique<Scene>(n);
  return *p;
}

const std::vector<Fpfh>& features(std::size_t n) {
  static std::map<std::size_t, std::vector<Fpfh>> cache;
  auto& f = cache[n];
  if (f.empty()) {
    Scene& sc = scene(n);
    f = compute_fpfh(sc.s.points, sc.s.normals, sc.s.tree, sc.all, sc.fs);
  }
  return f;
}

const ComputeBackend& backend(bool opencl) {
  static const auto cpu = make_cpu_backend();
  static const auto cl = make_backend(BackendKind::opencl);
  return opencl ? *cl : *cpu;
}

void BM_Fpfh(benchmark::State& state) {
  Scene& sc = scene(std::size_t(state.range(0)));
  const ComputeBackend& b = backend(state.range(1) != 0);
  for (auto _ : state) benchmark::DoNotOptimize(b.compute_fpfh(sc.s.points, sc.s.normals, sc.s.tree, sc.all, sc.fs));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

void BM_Match(benchmark::State& state) {
  const auto& q = features(std::size_t(state.range(0)));
  const auto& t = features(1000);
  const ComputeBackend& b = backend(state.range(1) != 0);
  for (auto _ : state) benchmark::DoNotOptimize(b.match_features(q, t, 4));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

struct ScoreSetup {
  std::vector<Eigen::Vector3f> scan = test::synthetic_shape(20000, 7);
  KdTree tree{scan};
  std::vector<Eigen::Vector3f> pts = test::synthetic_shape(300, 8);
  SacIaSettings s;
  ScoreSetup() {
    s.huber_delta = 0.05;  // the pipeline's proportions: δ = voxel ≈ size / 25, cap = 3 voxels
    s.penalty_cap = 0.15;
    s.inlier_distance = 0.05;
  }
  std::vector<Similarity> poses(std::size_t n) const {
    std::vector<Similarity> out;
    for (std::size_t h = 0; h < n; ++h) {
      CounterRng r(3, h);
      const Eigen::Vector3d axis = Eigen::Vector3d(draw_zyx([&] { return r.normal(); }).data()).normalized();
      // The shift, the scale, then the angle (draw_zyx: the order GCC took these arguments in).
      const Eigen::Vector3d shift = 0.3 * Eigen::Vector3d(draw_zyx([&] { return r.normal(); }).data());
      const double scale = 0.9 + 0.2 * r.uniform();
      out.push_back(Similarity::from_rotation_scale(Eigen::AngleAxisd(3 * r.uniform(), axis).toRotationMatrix(), scale, shift));
    }
    return out;
  }
};
ScoreSetup& score_setup() {
  static ScoreSetup s;
  return s;
}

void BM_Score(benchmark::State& state) {
  ScoreSetup& ss = score_setup();
  const auto poses = ss.poses(std::max<std::size_t>(1, std::size_t(state.range(0)) / ss.pts.size()));
  static std::map<bool, std::unique_ptr<PoseScorer>> scorers;
  const bool cl = state.range(1) != 0;
  auto& scorer = scorers[cl];
  if (!scorer) scorer = backend(cl).make_scorer(ss.tree, ss.pts, ss.s);
  for (auto _ : state) benchmark::DoNotOptimize(scorer->score(poses));
  state.SetItemsProcessed(state.iterations() * std::int64_t(poses.size() * ss.pts.size()));
}

void BM_FieldBuild(benchmark::State& state) {
  ScoreSetup& ss = score_setup();
  DistanceFieldSettings fs;
  fs.cap = ss.s.penalty_cap;
  fs.max_error = 0.25 * ss.s.huber_delta;
  std::size_t nodes = 0;
  for (auto _ : state) {
    const DistanceField f(ss.tree, fs);
    nodes = f.values().size();
    benchmark::DoNotOptimize(f.values().data());
  }
  state.counters["nodes"] = double(nodes);
}

void sizes(benchmark::internal::Benchmark* b) {
  for (const long n : {1000L, 10000L, 100000L, 1000000L})
    for (const long cl : {0L, 1L}) b->Args({n, cl});
  b->ArgNames({"n", "opencl"})->Unit(benchmark::kMillisecond)->UseRealTime();
}
// PoCL compiles a kernel for its (fixed) work-group size, and again for large grids, on the first
// launch: main() makes those launches, timed, before the runs (match and score at every size, on
// cheap inputs; FPFH at 1k only: a compile is < 2 % of its 1M-point run). The 1M-point runs are one
// iteration each.
BENCHMARK(BM_Fpfh)->Apply(sizes)->MinTime(0.2);
BENCHMARK(BM_Match)->Apply(sizes)->MinTime(0.2);
BENCHMARK(BM_Score)->Apply(sizes)->MinTime(0.2);
BENCHMARK(BM_FieldBuild)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

// Console output plus a table of CPU/OpenCL ratios at the end.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs)
      if (r.run_type == Run::RT_Iteration) times_[r.benchmark_name()] = r.GetAdjustedRealTime();
    ConsoleReporter::ReportRuns(runs);
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    std::printf("\nCPU (oneTBB) vs OpenCL: ms per call, ratio = CPU / OpenCL (> 1: OpenCL faster)\n");
    std::printf("%-6s %9s %12s %12s %8s\n", "stage", "n", "cpu ms", "opencl ms", "ratio");
    for (const char* stage : {"Fpfh", "Match", "Score"})
      for (const long n : {1000L, 10000L, 100000L, 1000000L}) {
        const auto key = [&](int cl) {
          return std::string("BM_") + stage + "/n:" + std::to_string(n) + "/opencl:" + std::to_string(cl) +
                 "/min_time:0.200/real_time";
        };
        if (!times_.count(key(0)) || !times_.count(key(1))) continue;
        const double c = times_[key(0)], o = times_[key(1)];
        std::printf("%-6s %9ld %12.3f %12.3f %8.2f\n", stage, n, c, o, c / o);
      }
    for (const auto& [name, t] : times_)
      if (name.rfind("BM_FieldBuild", 0) == 0) std::printf("distance field build (20k-point scan): %.1f ms\n", t);
  }

 private:
  std::map<std::string, double> times_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  const auto devices = jishou::cl::list_devices();
  const char* spec = std::getenv("JISHOU_OPENCL_DEVICE");
  std::printf("OpenCL device: %s\n", devices.empty() ? "none (the OpenCL rows run the CPU fallback)"
                                                      : jishou::cl::choose_device(devices, spec ? spec : "").name.c_str());
  // One-time costs of a process: building the programs, then the first launch of each kernel.
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  (void)backend(true);
  const auto t1 = Clock::now();
  {
    Scene& sc = scene(1000);
    const auto f = backend(true).compute_fpfh(sc.s.points, sc.s.normals, sc.s.tree, sc.all, sc.fs);
    benchmark::DoNotOptimize(backend(true).match_features(f, f, 4));
    ScoreSetup& ss = score_setup();
    const auto scorer = backend(true).make_scorer(ss.tree, ss.pts, ss.s);
    const std::vector<Fpfh> few(64);
    for (const std::size_t n : {1000, 10000, 100000, 1000000}) {
      benchmark::DoNotOptimize(scorer->score(ss.poses(n / ss.pts.size())));
      benchmark::DoNotOptimize(backend(true).match_features(std::vector<Fpfh>(n), few, 4));
    }
  }
  const auto t2 = Clock::now();
  const auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  std::printf("one-time: program builds %.0f ms, first launches (on small and cheap inputs, + a field build) %.0f ms\n",
              ms(t0, t1), ms(t1, t2));
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
