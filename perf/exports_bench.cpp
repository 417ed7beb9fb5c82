// The deliverables' cost (issue goal: ≤ 10 % of the run): the demo's building (Gate of Supreme
// Harmony, 94 components) and a three-building synthetic complex, each run twice in the same
// process — with every deliverable (roof.ifc, roof.city.json, placements.csv, report.html with
// its pictures, viewer.html, roof.glb with the scan, preview.png; the complex's report and
// CityJSON) and with none of them (placements.json and roof.glb only) as the baseline. Prints the
// time the writer spent on the outputs as a share of the run, and the run's time against the
// baseline's. Synthesis is outside the timings.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "perf/bench_main.hpp"
#include "scheduler/run.hpp"
#include "synth/starter_library.hpp"
#include "synth/synth.hpp"
#include "synth/truth_scoring.hpp"

namespace {
namespace fs = std::filesystem;

nlohmann::ordered_json run(const fs::path& input, const fs::path& out, const jishou::Library& lib, bool exports) {
  jishou::RunSettings st;
  st.out = out;
  fs::remove_all(st.out);
  st.library = lib.dir;
  st.scorer = jishou::truth_scorer_factory();
  st.threads = 2;
  st.detect = jishou::DetectSource::given;
  st.preview = exports;
  st.exports.ifc = st.exports.cityjson = st.exports.csv = st.exports.report = st.exports.viewer = exports;
  st.exports.glb_scan = exports;
  return jishou::run_buildings(jishou::resolve_run_inputs(input), st);
}

double outputs_seconds(const nlohmann::ordered_json& summary) {
  double s = 0;
  for (const auto& b : summary["per_building"]) s += b.value("outputs_seconds", 0.0);
  return s;
}

void BM_Deliverables(benchmark::State& state) {
  const fs::path root = fs::temp_directory_path() / "jishou-exports-bench";
  fs::remove_all(root);
  const jishou::Library lib = jishou::starter_library();
  jishou::synth_building(lib, jishou::gate_of_supreme_harmony(), root / "taihemen");
  jishou::synth_complex(lib, 3, 5, root / "complex", jishou::SynthSettings{});
  const fs::path inputs[] = {root / "taihemen", root / "complex" / "complex.toml"};
  const char* names[] = {"taihemen", "complex3"};
  for (auto _ : state)
    for (int i = 0; i < 2; ++i) {
      const auto none = run(inputs[i], root / (std::string(names[i]) + "-none"), lib, false);
      const auto all = run(inputs[i], root / (std::string(names[i]) + "-all"), lib, true);
      const double secs = all["seconds"].get<double>(), base = none["seconds"].get<double>();
      state.counters[std::string(names[i]) + "_outputs_share"] = outputs_seconds(all) / secs;
      state.counters[std::string(names[i]) + "_run_vs_none"] = secs / base;
      std::printf("%s: outputs %.2f s of a %.1f s run (%.1f %%); the run without deliverables %.1f s (ratio %.3f)\n", names[i],
                  outputs_seconds(all), secs, 100 * outputs_seconds(all) / secs, base, secs / base);
    }
  fs::remove_all(root);
}
BENCHMARK(BM_Deliverables)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) { return jishou::perf::run_benchmarks(argc, argv); }
