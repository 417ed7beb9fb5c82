// Realistic surveys (shared/notes/real-surveys-and-roofs.md): a synthetic complex of nine buildings
// (every roof type once; JISHOU_SURVEY_SEEDS="5,21" picks the complexes) surveyed by UAV flight
// lines and ground stations at 3 cm and at 4 cm, run with its detections given; the same buildings
// under the dense close survey are the baseline, in the same run. Prints per survey the fraction
// of true components within LoD 300, the ones placed more than 2 cm off (misplaced + false), the
// share skipped with a reason, the size grade's error (median and worst building, %), the tao
// shou's scale error (%) and pitch error (°) (median and worst), and the seconds per component as
// a ratio to the close survey's. Synthesis is outside the timings.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "scheduler/run.hpp"
#include "synth/starter_library.hpp"
#include "synth/synth.hpp"
#include "synth/truth_scoring.hpp"

namespace {
namespace fs = std::filesystem;

struct Survey {
  const char* name;
  const char* kind;
  double spacing;
};
const Survey kSurveys[] = {{"close", "close", 0.03}, {"uav3cm", "uav", 0.03}, {"uav4cm", "uav", 0.04}};

double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
double worst_of(const std::vector<double>& v) { return v.empty() ? 0 : *std::max_element(v.begin(), v.end()); }

Eigen::Matrix4d matrix_of(const nlohmann::json& j) {
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = j.at(std::size_t(r)).at(std::size_t(c)).get<double>();
  return T;
}
// The template's x axis (its nose) above the horizontal, degrees.
double pitch_deg(const Eigen::Matrix4d& T) {
  const Eigen::Vector3d x = T.topLeftCorner<3, 3>().col(0).normalized();
  return std::asin(std::clamp(x.z(), -1.0, 1.0)) * 180 / M_PI;
}
double scale_of(const Eigen::Matrix4d& T) { return T.topLeftCorner<3, 3>().colwise().norm().mean(); }

struct Figures {
  std::vector<double> grade_err, ts_scale_err, ts_pitch_err;
};

// Size grade and tao shou figures of one building: its placements against its truth.
void building_figures(const fs::path& placements, const fs::path& truth_file, Figures& f) {
  const auto pj = nlohmann::json::parse(std::ifstream(placements));
  const auto truth = nlohmann::json::parse(std::ifstream(truth_file));
  if (pj.contains("size_grade") && !pj["size_grade"]["grade"].is_null())
    f.grade_err.push_back(100 * std::abs(pj["size_grade"]["grade"].get<double>() / truth["size_grade"].get<double>() - 1));
  for (const auto& c : pj["components"]) {
    if (c["status"] != "placed" || c["class"] != "taoshou") continue;
    const Eigen::Matrix4d P = matrix_of(c["T"]);
    const nlohmann::json* best = nullptr;
    double d_best = 1e9;
    for (const auto& t : truth["components"]) {
      if (t["class"] != "taoshou") continue;
      const double d = (matrix_of(t["T"]).topRightCorner<3, 1>() - P.topRightCorner<3, 1>()).norm();
      if (d < d_best) d_best = d, best = &t;
    }
    if (!best || d_best > 0.5) continue;
    const Eigen::Matrix4d T = matrix_of((*best)["T"]);
    f.ts_scale_err.push_back(100 * std::abs(scale_of(P) / scale_of(T) - 1));
    f.ts_pitch_err.push_back(std::abs(pitch_deg(P) - pitch_deg(T)));
  }
}

void BM_RealisticSurvey(benchmark::State& state) {
  const auto seed = std::uint64_t(state.range(0));
  const fs::path root = fs::temp_directory_path() / ("jishou-survey-bench-" + std::to_string(seed));
  fs::remove_all(root);
  const jishou::Library lib = jishou::starter_library();
  std::vector<jishou::ComplexReport> reps;
  for (const Survey& s : kSurveys) {
    jishou::SynthSettings base;
    base.survey = s.kind;
    base.survey_spacing = s.spacing;
    reps.push_back(jishou::synth_complex(lib, 9, seed, root / s.name, base));
  }
  std::vector<nlohmann::ordered_json> runs(std::size(kSurveys));
  for (auto _ : state)
    for (std::size_t i = 0; i < std::size(kSurveys); ++i) {
      jishou::RunSettings st;
      st.out = root / (std::string(kSurveys[i].name) + "-out");
      fs::remove_all(st.out);
      st.library = lib.dir;
      st.scorer = jishou::truth_scorer_factory();
      st.threads = 2;
      st.preview = false;
      st.detect = jishou::DetectSource::given;
      runs[i] = jishou::run_buildings(jishou::resolve_run_inputs(root / kSurveys[i].name / "complex.toml"), st);
    }
  const double base_spc = runs[0]["component_seconds_mean"].get<double>();
  for (std::size_t i = 0; i < std::size(kSurveys); ++i) {
    const std::string n = kSurveys[i].name;
    const auto& a = runs[i]["accuracy"];
    const double truth_n = std::max(1.0, a["truth_components"].get<double>());
    state.counters[n + "_within_lod300"] = a["fraction_within_lod300"].get<double>();
    state.counters[n + "_placed_wrong"] = a["misplaced"].get<double>() + a["false_placements"].get<double>();
    state.counters[n + "_skipped_share"] = runs[i]["skipped"].get<double>() / truth_n;
    Figures f;
    for (const auto& b : reps[i].buildings)
      building_figures(root / (n + "-out") / b.dir.filename() / "placements.json", b.dir / "truth.json", f);
    state.counters[n + "_grade_err_pct_median"] = median_of(f.grade_err);
    state.counters[n + "_grade_err_pct_worst"] = worst_of(f.grade_err);
    state.counters[n + "_taoshou_scale_err_pct_median"] = median_of(f.ts_scale_err);
    state.counters[n + "_taoshou_scale_err_pct_worst"] = worst_of(f.ts_scale_err);
    state.counters[n + "_taoshou_pitch_err_deg_median"] = median_of(f.ts_pitch_err);
    state.counters[n + "_taoshou_pitch_err_deg_worst"] = worst_of(f.ts_pitch_err);
    state.counters[n + "_s_per_component_over_close"] = runs[i]["component_seconds_mean"].get<double>() / std::max(1e-9, base_spc);
  }
  fs::remove_all(root);
}

void seeds(benchmark::internal::Benchmark* b) {
  const char* env = std::getenv("JISHOU_SURVEY_SEEDS");
  std::stringstream ss(env ? env : "5");
  std::string item;
  while (std::getline(ss, item, ',')) b->Arg(std::stoll(item));
}

BENCHMARK(BM_RealisticSurvey)->Apply(seeds)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
