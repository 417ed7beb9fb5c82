// Sampling rates: area-uniform surface samples/s and virtual-scan rays/s (Embree), on an
// icosphere of 20480 triangles. Prints the machine's core count first.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <map>
#include <thread>

#include "engine/embree_scene.hpp"
#include "engine/sampling.hpp"

namespace {

jishou::Mesh icosphere(int levels) {
  const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;
  jishou::Mesh m;
  for (const auto& v : {Eigen::Vector3f(-1, t, 0), Eigen::Vector3f(1, t, 0), Eigen::Vector3f(-1, -t, 0),
                        Eigen::Vector3f(1, -t, 0), Eigen::Vector3f(0, -1, t), Eigen::Vector3f(0, 1, t),
                        Eigen::Vector3f(0, -1, -t), Eigen::Vector3f(0, 1, -t), Eigen::Vector3f(t, 0, -1),
                        Eigen::Vector3f(t, 0, 1), Eigen::Vector3f(-t, 0, -1), Eigen::Vector3f(-t, 0, 1)})
    m.vertices.push_back(v.normalized());
  m.faces = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
             {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
             {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::vector<std::array<std::uint32_t, 3>> next;
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
    auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
      const auto key = std::minmax(a, b);
      if (auto it = mid.find(key); it != mid.end()) return it->second;
      m.vertices.push_back((m.vertices[a] + m.vertices[b]).normalized());
      return mid[key] = std::uint32_t(m.vertices.size() - 1);
    };
    for (const auto& f : m.faces) {
      const std::uint32_t a = midpoint(f[0], f[1]), b = midpoint(f[1], f[2]), c = midpoint(f[2], f[0]);
      next.insert(next.end(), {{f[0], a, c}, {f[1], b, a}, {f[2], c, b}, {a, b, c}});
    }
    m.faces = std::move(next);
  }
  return m;
}

const jishou::Mesh& mesh() {
  static const jishou::Mesh m = icosphere(5);  // 20480 triangles
  return m;
}

void BM_AreaSampling(benchmark::State& state) {
  jishou::SurfaceSampleSettings s;
  s.points = std::size_t(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(jishou::sample_surface(mesh(), s).cloud.size());
  state.SetItemsProcessed(state.iterations() * state.range(0));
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

int main(int argc, char** argv) {
  std::printf("hardware threads: %u\n", std::thread::hardware_concurrency());
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
