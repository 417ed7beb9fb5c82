// The registration judge set (issue 15): every change is judged on all of these sets together, not on
// the public 24 alone. Sets: the public cases (shared/bench/cases); three seeds of the generated mix
// over the starter library (synth/case_mix: every scenario, near-symmetric shapes included); the
// same mix over meshes no template was made from (shared scanned figurines and statues); the
// bunny's real range scans under known similarities. Per set: cases within the tolerance, false
// accepts (accepted but not within it), fits not accepted by status, median error and time.
// Usage: judge_bench [--shared DIR] [--json FILE] [--threads N] [--per-seed N] [--sets a,b,...] [--cases]
#include <oneapi/tbb/task_arena.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include <fmt/format.h>

#include "engine/bench_case.hpp"
#include "engine/registration.hpp"
#include "library/atomic_file.hpp"
#include "library/cpus.hpp"
#include "library/median.hpp"
#include "library/mesh_io.hpp"
#include "synth/case_mix.hpp"
#include "synth/range_scan_cases.hpp"
#include "synth/starter_library.hpp"

namespace fs = std::filesystem;
using namespace jishou;

namespace {

struct Options {
  fs::path shared = fs::path(JISHOU_SHARED_DIR_DEFAULT);
  std::string json, sets = "public,gen-s11,gen-s12,gen-s13,other-meshes,bunny";
  int threads = 2;
  int per_seed = 52;  // 4 of each of the mix's 13 scenarios
  bool list_cases = false;
};

struct JudgeCase {
  BenchCase c;
  std::string scenario;
  bool upright = true;  // some template axis stands upright (the roof cases); the bunny scans: any pose
};

// Meshes of the shared data no template was made from, at sizes of ridge components.
std::vector<CaseSource> other_mesh_sources(const fs::path& shared) {
  const fs::path fig = shared / "data" / "cgal-scanned-figurines", st = shared / "data" / "odedstein-statues";
  const std::vector<fs::path> files = {fig / "ChineseDragon-10kv.off", fig / "armadillo.off", fig / "bull.off",
                                       fig / "lion-head.off", fig / "mannequin-devil.off",
                                       st / "demosthenes-low-res.obj", st / "lionstatue.obj"};
  static constexpr double kSizesM[] = {0.3, 0.45, 0.6};
  std::vector<CaseSource> out;
  for (const fs::path& f : files) {
    if (!fs::exists(f)) continue;
    out.push_back({f.stem().string(), read_mesh(f), kSizesM[out.size() % std::size(kSizesM)]});
  }
  return out;
}

std::vector<JudgeCase> mixed_cases(const std::vector<CaseSource>& sources, std::uint64_t seed, int count) {
  std::vector<JudgeCase> out;
  CaseMix mix(sources, seed);
  for (int i = 0; i < count; ++i) {
    const MixedCase m = mix.next();
    out.push_back({generate_case(m.mesh, m.spec), m.scenario, true});
  }
  return out;
}

std::vector<JudgeCase> load_set(const std::string& set, const Options& o) {
  std::vector<JudgeCase> out;
  if (set == "public") {
    const fs::path dir = o.shared / "bench" / "cases";
    if (fs::is_directory(dir))
      for (const auto& d : list_bench_cases(dir)) out.push_back({load_bench_case(d), "public", true});
  } else if (set.rfind("gen-s", 0) == 0) {
    static const std::vector<CaseSource> lib = library_sources(starter_library());
    out = mixed_cases(lib, std::stoull(set.substr(5)), o.per_seed);
  } else if (set == "other-meshes") {
    const auto sources = other_mesh_sources(o.shared);
    if (!sources.empty()) out = mixed_cases(sources, 21, o.per_seed);
  } else if (set == "bunny") {
    const fs::path dir = o.shared / "data" / "stanford-bunny-range-scans";
    if (fs::is_directory(dir))
      for (auto& rc : bunny_range_cases(dir)) out.push_back({std::move(rc.c), rc.anisotropic ? "aniso" : "iso", false});
  } else {
    throw UsageError("judge_bench: unknown set " + set);
  }
  return out;
}

struct Outcome {
  double error = INFINITY, seconds = 0;
  FitStatus status = FitStatus::failed;
  bool within = false, false_accept = false;
};

struct Tally {
  int cases = 0, within = 0, accepted = 0, false_accepts = 0;
  std::vector<double> errors, seconds;
  void add(const Outcome& r) {
    ++cases;
    within += r.within;
    accepted += r.status == FitStatus::accepted;
    false_accepts += r.false_accept;
    errors.push_back(r.error);
    seconds.push_back(r.seconds);
  }
  nlohmann::json json() const {
    return {{"cases", cases}, {"within", within}, {"accepted", accepted}, {"false_accepts", false_accepts},
            {"median_error_m", errors.empty() ? 0.0 : median(errors)}, {"median_seconds", seconds.empty() ? 0.0 : median(seconds)}};
  }
};

Outcome judge(const JudgeCase& jc, int threads, nlohmann::json& row) {
  RegistrationSettings rs;
  rs.acceptance.tolerance_m = jc.c.tolerance_m;
  rs.up_any_axis = jc.upright;
  rs.region = jc.c.region;
  rs.diagnostics = true;
  RegistrationResult r;
  tbb::task_arena(threads).execute([&] { r = register_template(jc.c.templ, jc.c.scan, rs); });
  Outcome o;
  o.error = r.has_pose ? bench_error_m(jc.c.templ, r.T, *jc.c.truth) : INFINITY;
  o.seconds = r.seconds.total;
  o.status = r.status;
  o.within = o.error < jc.c.tolerance_m;
  o.false_accept = r.status == FitStatus::accepted && !o.within;
  const FitQuality& q = r.quality;
  PoseDifference pd;
  if (r.has_pose) pd = compare_poses(jc.c.templ, r.T, *jc.c.truth);
  row = {{"angle_deg", pd.angle_deg}, {"shift_m", pd.centroid_shift_m},
         {"scale_ratio", {pd.scale_ratio.x(), pd.scale_ratio.y(), pd.scale_ratio.z()}}, {"name", jc.c.name}, {"scenario", jc.scenario}, {"points", jc.c.scan.size()},
         {"error_m", std::isfinite(o.error) ? o.error : -1.0}, {"tolerance_m", jc.c.tolerance_m},
         {"status", to_string(r.status)}, {"reason", r.reason}, {"seconds", o.seconds},
         {"rms_m", q.rms_m}, {"coverage", q.coverage}, {"inliers", q.inliers}, {"scan_noise_m", q.scan_noise_m}, {"residual_m", q.residual_m},
         {"explained", q.explained}, {"runner_up", q.runner_up},
         {"runner_up_turn_deg", q.runner_up_turn_deg}, {"runner_up_apart_m", q.runner_up_apart_m}};
  return o;
}

std::string fraction(int a, int b) { return fmt::format("{}/{} ({:.1f} %)", a, b, 100.0 * a / std::max(1, b)); }

void print_row(const std::string& name, const Tally& t) {
  std::cout << fmt::format("{:<16} {:>6} {:>18} {:>9} {:>8} {:>11.2f} {:>10.3f}\n", name, t.cases, fraction(t.within, t.cases),
                           t.accepted, t.false_accepts, 1000 * median(t.errors), median(t.seconds));
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--cases") o.list_cases = true;
    else if (a == "--shared" && has_value) o.shared = argv[++i];
    else if (a == "--json" && has_value) o.json = argv[++i];
    else if (a == "--threads" && has_value) o.threads = std::stoi(argv[++i]);
    else if (a == "--per-seed" && has_value) o.per_seed = std::stoi(argv[++i]);
    else if (a == "--sets" && has_value) o.sets = argv[++i];
    else throw UsageError("usage: judge_bench [--shared DIR] [--json FILE] [--threads N] [--per-seed N] [--sets a,b] [--cases]");
  }
  return o;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::size_t a = 0;
  while (a <= s.size()) {
    const std::size_t b = std::min(s.find(',', a), s.size());
    if (b > a) out.push_back(s.substr(a, b - a));
    a = b + 1;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) try {
  const Options o = parse(argc, argv);
  std::cout << fmt::format("judge_bench: {} CPUs granted, {} threads per fit\n", granted_cpus(), o.threads);
  nlohmann::json doc = {{"schema", "jishou-judge-bench-1"}, {"threads", o.threads}, {"sets", nlohmann::json::object()}};
  std::cout << fmt::format("{:<16} {:>6} {:>18} {:>9} {:>8} {:>11} {:>10}\n", "set", "cases", "within tolerance", "accepted",
                           "false", "median_mm", "median_s");
  Tally all;
  std::map<std::string, Tally> by_scenario;
  for (const std::string& set : split(o.sets)) {
    const auto cases = load_set(set, o);
    if (cases.empty()) {
      std::cout << fmt::format("{:<16} no data, skipped\n", set);
      continue;
    }
    Tally t;
    nlohmann::json rows = nlohmann::json::array();
    for (const JudgeCase& jc : cases) {
      nlohmann::json row;
      const Outcome r = judge(jc, o.threads, row);
      t.add(r);
      all.add(r);
      by_scenario[set == "public" || set == "bunny" ? set : jc.scenario].add(r);
      if (o.list_cases || r.false_accept)
        std::cout << fmt::format("  {:<44} {:>9.1f} mm  {:<10} {}{}\n", jc.c.name, 1000 * r.error, to_string(r.status),
                                 row["reason"].get<std::string>(), r.false_accept ? "   <- FALSE ACCEPT" : "");
      rows.push_back(std::move(row));
    }
    print_row(set, t);
    doc["sets"][set] = t.json();
    doc["sets"][set]["rows"] = std::move(rows);
  }
  std::cout << "\nby scenario (all sets):\n";
  for (const auto& [name, t] : by_scenario) print_row(name, t);
  std::cout << "\n";
  print_row("all", all);
  std::cout << fmt::format("false accepts per 200 fits: {:.2f} (goal <= 1)\n", 200.0 * all.false_accepts / std::max(1, all.cases));
  doc["all"] = all.json();
  if (!o.json.empty()) write_text_atomic(o.json, doc.dump(1) + "\n");
  return 0;
} catch (const std::exception& e) {
  std::cerr << "judge_bench: " << e.what() << "\n";
  return 1;
}
