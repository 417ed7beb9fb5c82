// A synthetic complex through `run_buildings` on 2 threads: components per second, the cost of a
// component in the graph (threads / rate) against its own compute time (crop + confidence rule +
// registration, measured inside the node), and the peak RSS (getrusage) after 5 and after 20
// buildings — flat when the limiter nodes bound the memory. JISHOU_COMPLEX_SIZES="5,20" (default)
// picks the sizes; synthesis is outside the timing.
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "synth/truth_scoring.hpp"
#include "synth/starter_library.hpp"
#include "scheduler/run.hpp"
#include "synth/synth.hpp"

namespace {
namespace fs = std::filesystem;

double peak_rss_mb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return double(ru.ru_maxrss) / 1024.0;
}

void BM_Complex(benchmark::State& state) {
  const int n = int(state.range(0));
  const fs::path root = fs::temp_directory_path() / ("jishou-complex-bench-" + std::to_string(n));
  fs::remove_all(root);
  const jishou::Library lib = jishou::starter_library();
  jishou::synth_complex(lib, n, 2024, root / "site");
  nlohmann::ordered_json s;
  for (auto _ : state) {
    fs::remove_all(root / "out");
    jishou::RunSettings st;
    st.out = root / "out";
    st.library = lib.dir;
    st.scorer = jishou::truth_scorer_factory();
    st.threads = 2;
    st.preview = true;
    s = jishou::run_buildings(jishou::resolve_run_inputs(root / "site" / "complex.toml"), st);
  }
  const double cps = s["components_per_second"].get<double>();
  const double in_node = s["component_seconds_mean"].get<double>();
  state.counters["buildings"] = double(n);
  state.counters["components"] = s["components"].get<double>();
  state.counters["components_per_s"] = cps;
  state.counters["s_per_component_graph"] = cps > 0 ? 2.0 / cps : 0;
  state.counters["s_per_component_node"] = in_node;
  state.counters["peak_rss_mb"] = peak_rss_mb();
  if (s.contains("accuracy")) state.counters["within_lod300"] = s["accuracy"]["fraction_within_lod300"].get<double>();
  fs::remove_all(root);
}

void sizes(benchmark::internal::Benchmark* b) {
  const char* env = std::getenv("JISHOU_COMPLEX_SIZES");
  std::stringstream ss(env ? env : "5,20");
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) b->Arg(std::stoi(item));
}

BENCHMARK(BM_Complex)->Apply(sizes)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
