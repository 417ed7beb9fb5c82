// KdTree: build time and 1-NN query rate at 10k and 100k random points.
#include <benchmark/benchmark.h>

#include "engine/kdtree.hpp"
#include "library/random.hpp"
#include "perf/bench_main.hpp"

namespace {

std::vector<Eigen::Vector3f> cloud(std::size_t n, std::uint64_t seed) {
  jishou::CounterRng rng(seed, 0);
  std::vector<Eigen::Vector3f> p(n);
  for (auto& v : p) v = Eigen::Vector3d(jishou::draw_zyx([&] { return rng.uniform(); }).data()).cast<float>();
  return p;
}

void BM_Build(benchmark::State& state) {
  const auto pts = cloud(std::size_t(state.range(0)), 1);
  for (auto _ : state) {
    jishou::KdTree tree(pts);
    benchmark::DoNotOptimize(tree.size());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_Build)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);

void BM_Nearest(benchmark::State& state) {
  const auto pts = cloud(std::size_t(state.range(0)), 1);
  const auto queries = cloud(4096, 2);
  const jishou::KdTree tree(pts);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(tree.nearest(queries[i++ & 4095]));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Nearest)->Arg(10000)->Arg(100000);

}  // namespace

int main(int argc, char** argv) { return jishou::perf::run_benchmarks(argc, argv); }
