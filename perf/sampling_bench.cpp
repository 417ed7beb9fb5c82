// Sampling rates: area-uniform surface samples/s and virtual-scan rays/s (Embree), on an
// icosphere of 20480 triangles. Prints the machine's core count first.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>

#include "engine/embree_scene.hpp"
#include "engine/sampling.hpp"
#include "perf/bench_main.hpp"
#include "tests/fixtures.hpp"

namespace {

const jishou::Mesh& mesh() {
  static const jishou::Mesh m = jishou::test::icosphere_mesh(5);  // 20480 triangles
  return m;
}

void BM_AreaSampling(benchmark::State& state) {
  jishou::SurfaceSampleSettings s;
  s.points = std::size_t(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(jishou::sample_surface(mesh(), s).cloud.size());
  state.SetItemsProcessed(state.iterations() * state.range(0));
  state.counters["samples_per_s"] =
      benchmark::Counter(double(state.iterations()) * double(state.range(0)), benchmark::Counter::kIsRate);
  state.SetLabel("samples");
}
BENCHMARK(BM_AreaSampling)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_VirtualScan(benchmark::State& state) {
  jishou::VirtualScanSettings s;
  s.viewpoints = jishou::ring_viewpoints(mesh(), 4, 20.0, 3.0);
  s.rays_per_view = std::size_t(state.range(0));
  std::size_t hits = 0;
  for (auto _ : state) hits = jishou::virtual_scan(mesh(), s).hits;  // includes the BVH build
  state.SetItemsProcessed(state.iterations() * 4 * state.range(0));
  state.counters["hits"] = double(hits);
  state.counters["hits_per_s"] = benchmark::Counter(double(state.iterations()) * double(hits), benchmark::Counter::kIsRate);
  state.SetLabel("rays (4 views, BVH build included)");
}
BENCHMARK(BM_VirtualScan)->Arg(250000)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SceneBuild(benchmark::State& state) {
  for (auto _ : state) {
    jishou::EmbreeScene scene(mesh());
    benchmark::DoNotOptimize(scene.faces());
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(mesh().faces.size()));
  state.SetLabel("triangles");
}
BENCHMARK(BM_SceneBuild)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) { return jishou::perf::run_benchmarks(argc, argv); }
