// `jishou bench CASES_DIR`: runs every registration case folder (shared/bench/FORMAT.md), prints a
// table and a summary; scores against case.json truth when present (the estimate never reads it).
#include <fmt/format.h>
#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "engine/bench_case.hpp"
#include "engine/registration.hpp"
#include "library/atomic_file.hpp"
#include "library/median.hpp"
#include "library/error.hpp"
#include "library/random.hpp"
#include "library/cpus.hpp"
#include "library/log.hpp"
#include "engine/backend_choice.hpp"
#include "tools/command_registry.hpp"
#include "tools/library_choice.hpp"
#include "tools/registration_report.hpp"

namespace jishou::cli {
namespace {

struct BenchOptions {
  std::string dir;
  int threads = 0;
  std::string json_path;
  std::string filter;
  std::uint64_t seed = 1;
  bool diagnose = false;
  bool no_up_prior = false;
  std::string up_axis;
  std::string backend = "cpu";
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(std::ceil(p * double(v.size()))) - 1)];
}

void run_bench(const BenchOptions& o) {
  const int threads = o.threads > 0 ? o.threads : granted_cpus();
  const auto cases = list_bench_cases(o.dir);
  if (cases.empty())
    throw MissingInput(o.dir, "no registration cases here (folders holding template.ply and scan.ply; see FORMAT.md)");
  const std::unique_ptr<ComputeBackend> backend = make_backend(parse_backend(o.backend));
  nlohmann::json out_cases = nlohmann::json::array();
  std::vector<double> errors, secs, st_sampling, st_features, st_coarse, st_fine;
  int scored = 0, success = 0, accepted = 0, ran = 0;
  std::cout << fmt::format("{:<34} {:>10} {:>10} {:>8} {:>8} {:>22}\n", "case", "status", "error_mm", "ok", "seconds",
                           "scale");
  tbb::task_arena arena(threads);
  for (const auto& dir : cases) {
    const std::string name = dir.filename().string();
    if (!o.filter.empty() && name.find(o.filter) == std::string::npos) continue;
    const BenchCase c = load_bench_case(dir);
    RegistrationSettings rs;
    rs.seed = o.seed;
    rs.acceptance.tolerance_m = c.tolerance_m;
    rs.up_any_axis = !o.no_up_prior;
    if (!o.up_axis.empty()) rs.up_axis = parse_axis(o.up_axis, "--up-axis");
    rs.backend = backend.get();
    rs.diagnostics = true;
    rs.region = c.region;  // the location prior a run gives
    if (o.diagnose && c.truth)
      rs.observer = [&](const char* stage, const Eigen::Matrix4d& T, double score) {
        log_info("{} {:<8} error {:8.2f} mm  score {:.3g}", name, stage, bench_error_m(c.templ, T, *c.truth) * 1000,
                 score);
      };
    RegistrationResult r;
    arena.execute([&] { r = register_template(c.templ, c.scan, rs); });
    ++ran;
    nlohmann::json j = registration_json(r);
    j["name"] = name;
    std::string err_text = "-", ok_text = "-";
    if (c.truth) {
      ++scored;
      const double e = r.has_pose ? bench_error_m(c.templ, r.T, *c.truth) : INFINITY;
      const bool ok = e < c.tolerance_m;
      success += ok;
      errors.push_back(e);
      j["error_m"] = std::isfinite(e) ? nlohmann::json(e) : nlohmann::json(nullptr);
      j["success"] = ok;
      err_text = std::isfinite(e) ? fmt::format("{:.2f}", e * 1000) : "none";
      ok_text = ok ? "yes" : "NO";
    }
    accepted += r.status == FitStatus::accepted;
    secs.push_back(r.seconds.total);
    st_sampling.push_back(r.seconds.sampling);
    st_features.push_back(r.seconds.features);
    st_coarse.push_back(r.seconds.coarse);
    st_fine.push_back(r.seconds.fine);
    std::cout << fmt::format("{:<34} {:>10} {:>10} {:>8} {:>8.3f} {:>22}\n", name, to_string(r.status), err_text,
                             ok_text, r.seconds.total,
                             r.has_pose ? fmt::format("{:.3f} {:.3f} {:.3f}", r.scale.x(), r.scale.y(), r.scale.z())
                                        : "-");
    out_cases.push_back(std::move(j));
  }
  nlohmann::json summary = {{"cases", ran},
                            {"backend", backend->name()},
                            {"threads", threads},
                            {"seed", o.seed},
                            {"accepted", accepted},
                            {"median_seconds", median(secs)},
                            {"p90_seconds", percentile(secs, 0.9)},
                            {"total_seconds", [&] {
                               double t = 0;
                               for (double s : secs) t += s;
                               return t;
                             }()},
                            {"median_stage_seconds",
                             {{"sampling", median(st_sampling)},
                              {"features", median(st_features)},
                              {"coarse", median(st_coarse)},
                              {"fine", median(st_fine)}}}};
  if (scored > 0) {
    summary["scored"] = scored;
    summary["success"] = success;
    summary["median_error_m"] = median(errors);
  }
  std::cout << fmt::format("\n{} cases, {} threads, backend {}: {} accepted", ran, threads, backend->name(), accepted);
  if (scored > 0)
    std::cout << fmt::format("; success {}/{} (error < tolerance), median error {:.2f} mm", success, scored,
                             median(errors) * 1000);
  std::cout << fmt::format("; median {:.3f} s, p90 {:.3f} s per case\n", median(secs), percentile(secs, 0.9));
  std::cout << fmt::format("median stage seconds: sampling {:.4f}, features {:.4f}, coarse {:.4f}, fine {:.4f}\n",
                           median(st_sampling), median(st_features), median(st_coarse), median(st_fine));
  if (!o.json_path.empty()) {
    const nlohmann::json doc = {{"schema", "jishou-bench-1"}, {"cases", out_cases}, {"summary", summary}};
    write_text_atomic(o.json_path, doc.dump(1) + "\n");
  }
}

void setup(CLI::App& app, int&) {
  auto opts = std::make_shared<BenchOptions>();
  auto* sub = app.add_subcommand("bench", "Run every registration case folder of CASES_DIR and summarise");
  sub->add_option("CASES_DIR", opts->dir, "Folder of case folders (template.ply, scan.ply, case.json)")->required();
  sub->add_option("--threads", opts->threads, "Threads (default: the CPUs granted to the process)")
      ->check(CLI::Range(1, 4096));
  sub->add_option("--json", opts->json_path, "Write {cases:[…], summary:{…}} to this file");
  sub->add_option("--filter", opts->filter, "Only cases whose name contains this text");
  sub->add_option("--seed", opts->seed, "Random seed of the registration");
  sub->add_option("--backend", opts->backend, "FPFH, matching and scoring on: cpu (oneTBB), opencl, auto")
      ->check(CLI::IsMember({"cpu", "opencl", "auto"}));
  sub->add_flag("--no-up-prior", opts->no_up_prior,
                "Drop the prior that some template axis stands upright in the world (+z up)");
  sub->add_option("--up-axis", opts->up_axis,
                  "Template axis that stands upright in every case (x, y, z, -x, …), as a run knows (+z)")
      ->excludes("--no-up-prior");
  sub->add_flag("--diagnose", opts->diagnose, "Log the error of every intermediate pose against the truth (stderr)");
  sub->footer(example("jishou bench ../shared/bench/cases --threads 2 --json bench.json"));
  sub->callback([opts] { run_bench(*opts); });
}

}  // namespace
}  // namespace jishou::cli

JISHOU_REGISTER_COMMAND(300, jishou::cli::setup);

// `jishou bench-gen`: writes registration cases of the FORMAT.md layout from library templates.
#include "synth/case_generator.hpp"
#include "synth/case_mix.hpp"
#include "library/catalogue.hpp"
#include "synth/building_cases.hpp"
#include "scheduler/building_input.hpp"

namespace jishou::cli {
namespace {

struct GenOptions {
  std::string out, library, from_building;
  int count = 8;
  std::uint64_t seed = 1;
};

void run_gen(const GenOptions& o) {
  const Library lib = cli::open_library_or_starter(o.library);
  if (lib.entries.empty()) throw DataError(lib.dir / "catalogue.json", "the library has no templates");
  if (!o.from_building.empty()) {
    const BuildingInput b = load_building(o.from_building);
    if (!b.truth)
      throw MissingInput(b.dir / kBuildingFile, "the building has no truth.json (only synthetic buildings can be cut into cases)");
    if (!b.detections) throw MissingInput(b.dir / kBuildingFile, "the building has no detections file");
    const BuildingCasesReport r = write_building_cases(lib, {b.id, b.cloud, *b.detections, *b.truth}, o.out);
    std::cout << fmt::format("{}: {} cases written, {} detections skipped (no true component of their type)\n", o.out,
                             r.cases, r.skipped);
    return;
  }
  const std::vector<CaseSource> sources = library_sources(lib);
  CaseMix mix(sources, o.seed);
  for (int i = 0; i < o.count; ++i) {
    const MixedCase m = mix.next();
    const BenchCase c = generate_case(m.mesh, m.spec);
    write_bench_case(c, m.spec, std::filesystem::path(o.out) / m.spec.name);
    std::cout << fmt::format("{}  {} points\n", m.spec.name, c.scan.size());
  }
}

void setup_gen(CLI::App& app, int&) {
  auto o = std::make_shared<GenOptions>();
  auto* sub = app.add_subcommand("bench-gen", "Generate registration cases (FORMAT.md layout) from library templates");
  sub->add_option("--out", o->out, "Folder to write the case folders into")->required();
  sub->add_option("--count", o->count, "Number of cases")->check(CLI::Range(1, 10000));
  sub->add_option("--seed", o->seed, "Seed of the cases");
  sub->add_option("--library", o->library, "Library folder (default: the starter library)");
  sub->add_option("--from-building", o->from_building,
                  "Cut the cases from a synthetic building folder instead: each detection's crop with its true pose");
  sub->footer(example("jishou bench-gen --out my-cases --count 16 --seed 7 && jishou bench my-cases") +
              "  jishou synth --preset taihemen --out th && jishou bench-gen --from-building th --out th-cases\n");
  sub->callback([o] { run_gen(*o); });
}

}  // namespace
}  // namespace jishou::cli

JISHOU_REGISTER_COMMAND(310, jishou::cli::setup_gen);
