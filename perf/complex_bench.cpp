// A synthetic complex through `run_buildings` on 2 threads: components per second, the cost of a
// component in the graph (threads / rate) against its own compute time (crop + confidence rule +
// registration, measured inside the node), and the peak RSS of the run (VmHWM, reset before it) at
// 20 and at 80 buildings, with their ratio (issue 15: ≤ 1.10 — flat when the limiter nodes bound the
// memory and the run-wide outputs stream). JISHOU_COMPLEX_SIZES="20,80" (default) picks the sizes;
// synthesis is outside the timing and the peak.
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <sstream>

#include "synth/truth_scoring.hpp"
#include "synth/starter_library.hpp"
#include "scheduler/run.hpp"
#include "synth/synth.hpp"

namespace {
namespace fs = std::filesystem;

// The process's peak resident set since the last reset (Linux VmHWM), MB.
double peak_rss_mb() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  rusage ru{};  // no /proc: the lifetime peak
  getrusage(RUSAGE_SELF, &ru);
  return double(ru.ru_maxrss) / 1024.0;
}

// Resets the peak to the current resident set (Linux clear_refs 5); false where it cannot.
bool reset_peak_rss() {
  std::ofstream f("/proc/self/clear_refs");
  f << "5";
  return bool(f.flush());
}

double first_peak_mb = 0;  // the first size's peak: the baseline of the ratio

void BM_Complex(benchmark::State& state) {
  const int n = int(state.range(0));
  const fs::path root = fs::temp_directory_path() / ("jishou-complex-bench-" + std::to_string(n));
  fs::remove_all(root);
  const jishou::Library lib = jishou::starter_library();
  jishou::synth_complex(lib, n, 2024, root / "site");
  nlohmann::ordered_json s;
  const bool reset = reset_peak_rss();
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
  const double peak = peak_rss_mb();
  if (first_peak_mb == 0) first_peak_mb = peak;
  state.counters["peak_rss_mb"] = peak;
  state.counters["template_models_built"] = s["template_models"].get<double>();
  state.counters["template_cache_peak_mb"] = s["template_cache_peak_mb"].get<double>();
  state.counters["peak_rss_vs_first"] = peak / first_peak_mb;
  if (!reset) state.SetLabel("peak RSS not resettable: lifetime peaks");
  if (s.contains("accuracy")) state.counters["within_lod300"] = s["accuracy"]["fraction_within_lod300"].get<double>();
  fs::remove_all(root);
}

void sizes(benchmark::internal::Benchmark* b) {
  const char* env = std::getenv("JISHOU_COMPLEX_SIZES");
  std::stringstream ss(env ? env : "20,80");
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) b->Arg(std::stoi(item));
}

BENCHMARK(BM_Complex)->Apply(sizes)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
