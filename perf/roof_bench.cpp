// The roof from the cloud alone on synthetic complexes (12 buildings over all nine roof types;
// JISHOU_ROOF_SEEDS="5,21" picks the complexes): the same complex run with its detections given
// (the baseline, same run) and withheld (--detect cloud). Prints per seed the fraction of true
// components placed within LoD 300 and the false placements of both, the grade and — with the
// roof type not given — the roof type right per building, the roof stage's share of the cloud
// run's time, the ratio of the two runs' times and the buildings whose roof was not found; and the
// finder alone: the share of true components a cloud detection of their class finds (its box
// centre within kFoundPlanM of the component in plan) and the detections finding none of their
// class; and beside them OpenCV's point-pair-feature detector (perf/ppf_peer.hpp) given the crop
// boxing each true component: its fraction within LoD 300, its fraction near (box centre within
// 0.1 m) and its time over the cloud run's (it runs on one thread, the run on two). Synthesis is
// outside the timings.
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "engine/cloud_io.hpp"
#include "perf/ppf_peer.hpp"
#include "roof/roof_finder.hpp"
#include "scheduler/cloud_detections.hpp"
#include "scheduler/run.hpp"
#include "synth/starter_library.hpp"
#include "synth/synth.hpp"
#include "synth/truth_scoring.hpp"

namespace {
namespace fs = std::filesystem;

nlohmann::ordered_json run(const fs::path& site, const fs::path& out, const jishou::Library& lib, jishou::DetectSource src) {
  fs::remove_all(out);
  jishou::RunSettings st;
  st.out = out;
  st.library = lib.dir;
  st.scorer = jishou::truth_scorer_factory();
  st.threads = 2;
  st.preview = false;
  st.detect = src;
  return jishou::run_buildings(jishou::resolve_run_inputs(site / "complex.toml"), st);
}

constexpr double kFoundPlanM = 0.6;  // a detection finds a component of its class this near in plan (m)

struct Found {
  int found = 0, truth = 0, unmatched = 0;
};

// True components found by the building's cloud detections (nearest free one of the class first,
// in truth order), and the detections left over.
Found found_in_slots(const nlohmann::json& truth, const nlohmann::json& dets) {
  Found f;
  std::vector<std::pair<std::string, Eigen::Vector2d>> d;
  for (const auto& x : dets["detections"]) {
    const auto& lo = x["box"]["min"];
    const auto& hi = x["box"]["max"];
    d.push_back({x["class"].get<std::string>(), Eigen::Vector2d(lo[0].get<double>() + hi[0].get<double>(),
                                                                lo[1].get<double>() + hi[1].get<double>()) / 2});
  }
  std::vector<bool> used(d.size(), false);
  for (const auto& c : truth["components"]) {
    ++f.truth;
    const Eigen::Vector2d p(c["T"][0][3].get<double>(), c["T"][1][3].get<double>());
    std::size_t best = d.size();
    for (std::size_t k = 0; k < d.size(); ++k)
      if (!used[k] && d[k].first == c["class"] && (d[k].second - p).norm() < kFoundPlanM &&
          (best == d.size() || (d[k].second - p).norm() < (d[best].second - p).norm()))
        best = k;
    if (best < d.size()) used[best] = true, ++f.found;
  }
  f.unmatched = int(std::count(used.begin(), used.end(), false));
  return f;
}

void BM_RoofFromCloud(benchmark::State& state) {
  const auto seed = std::uint64_t(state.range(0));
  const fs::path root = fs::temp_directory_path() / ("jishou-roof-bench-" + std::to_string(seed));
  fs::remove_all(root);
  const jishou::Library lib = jishou::starter_library();
  const jishou::ComplexReport rep = jishou::synth_complex(lib, 12, seed, root / "site");
  nlohmann::ordered_json given, cloud;
  double roof_seconds = 0, given_s = 0, cloud_s = 0;
  int types_right = 0, grades_right = 0, roofs_missed = 0;
  Found found;
  jishou::PpfPeerResult peer;
  for (auto _ : state) {
    auto t0 = std::chrono::steady_clock::now();
    given = run(root / "site", root / "given", lib, jishou::DetectSource::given);
    given_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    t0 = std::chrono::steady_clock::now();
    cloud = run(root / "site", root / "cloud", lib, jishou::DetectSource::cloud);
    cloud_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  roof_seconds = 0;
  for (const auto& b : rep.buildings) {
    const std::string id = b.dir.filename().string();
    const auto roof = nlohmann::json::parse(std::ifstream(root / "cloud" / id / "roof.json"));
    const auto truth = nlohmann::json::parse(std::ifstream(b.dir / "truth.json"));
    if (roof.value("status", "") != "found") {  // no roof: its grade and type count as wrong
      ++roofs_missed;
      found.truth += int(truth["components"].size());  // none of them found
      continue;
    }
    roof_seconds += roof["seconds"]["fit"].get<double>() + roof["seconds"]["components"].get<double>();
    const Found fb = found_in_slots(truth, nlohmann::json::parse(std::ifstream(root / "cloud" / id / "cloud_detections.json")));
    found.found += fb.found, found.truth += fb.truth, found.unmatched += fb.unmatched;
    grades_right += roof["grade"] == truth["grade"];
    // The roof type with none given: the fit's model selection alone.
    const jishou::RoofFinding f = jishou::find_roof(jishou::read_cloud(b.dir / "scan.ply"), jishou::roof_finder_settings(lib, ""));
    types_right += f.fit.model.roof_type == truth["roof_type"].get<std::string>();
  }
  jishou::PpfPeer ppf(lib);
  for (const auto& b : rep.buildings) {  // the generic peer, given the crop boxing each true component
    const jishou::PpfPeerResult p = ppf.building(b.dir);
    peer.truth += p.truth, peer.within_lod300 += p.within_lod300, peer.near += p.near, peer.seconds += p.seconds;
  }
  const auto& ga = given["accuracy"];
  const auto& ca = cloud["accuracy"];
  state.counters["given_within_lod300"] = ga["fraction_within_lod300"].get<double>();
  state.counters["given_false"] = ga["false_placements"].get<double>();
  state.counters["cloud_within_lod300"] = ca["fraction_within_lod300"].get<double>();
  state.counters["cloud_false"] = ca["false_placements"].get<double>();
  state.counters["cloud_over_given_within"] = ca["placed_within_lod300"].get<double>() / std::max(1.0, ga["placed_within_lod300"].get<double>());
  state.counters["grades_right"] = grades_right;
  state.counters["found_in_slots"] = double(found.found) / std::max(1, found.truth);
  state.counters["found_unmatched"] = found.unmatched;
  state.counters["types_right_not_given"] = types_right;
  state.counters["buildings"] = double(rep.buildings.size());
  state.counters["roofs_not_found"] = roofs_missed;
  state.counters["roof_stage_share"] = roof_seconds / std::max(cloud_s, 1e-9);
  state.counters["cloud_over_given_time"] = cloud_s / std::max(given_s, 1e-9);
  state.counters["ppf_within_lod300"] = double(peer.within_lod300) / std::max(1, peer.truth);
  state.counters["ppf_near_10cm"] = double(peer.near) / std::max(1, peer.truth);
  state.counters["ppf_over_cloud_time"] = peer.seconds / std::max(cloud_s, 1e-9);
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  state.counters["peak_rss_mb"] = double(ru.ru_maxrss) / 1024.0;
  fs::remove_all(root);
}

void seeds(benchmark::internal::Benchmark* b) {
  const char* env = std::getenv("JISHOU_ROOF_SEEDS");
  std::stringstream ss(env ? env : "5");
  std::string item;
  while (std::getline(ss, item, ',')) b->Arg(std::stoll(item));
}

BENCHMARK(BM_RoofFromCloud)->Apply(seeds)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
