// `jishou demo`: the main job on embedded data — builds the starter library, surveys one of its
// templates sitting on a roof ridge (Embree, noise, survey offset), registers it, and reports.
#include <fmt/format.h>
#include <oneapi/tbb/task_arena.h>

#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "synth/truth_scoring.hpp"
#include "detection/imaging_module.hpp"
#include "engine/bench_case.hpp"
#include "synth/case_generator.hpp"
#include "engine/cloud_io.hpp"
#include "engine/registration.hpp"
#include "library/atomic_file.hpp"
#include "library/catalogue.hpp"
#include "library/cpus.hpp"
#include "library/error.hpp"
#include "synth/starter_library.hpp"
#include "scheduler/building_input.hpp"
#include "scheduler/run.hpp"
#include "synth/synth.hpp"
#include "tools/command_registry.hpp"
#include "tools/registration_report.hpp"

namespace jishou::cli {
namespace {
namespace fs = std::filesystem;

struct DemoOptions {
  std::string out = "demo-out";
  std::string code = "DHRDEZS02";
  std::uint64_t seed = 1;
  int threads = 0;
  bool single = false;
};

void run_demo(const DemoOptions& o) {
  const fs::path out = o.out;
  if (!o.single) (void)imaging();  // the building run's report and preview: a broken install fails before writing
  // Arguments before any file is written: the code must be one of the starter library's (its
  // cached copy answers without writing OUT).
  if (!fs::exists(out / "library" / "catalogue.json") && !starter_library().find(o.code))
    throw UsageError(fmt::format("--code {}: not in the starter library (see `jishou library list`)", o.code));
  const Library lib = fs::exists(out / "library" / "catalogue.json") ? load_library(out / "library")
                                                                      : write_starter_library(out / "library");
  const Entry* e = lib.find(o.code);
  if (!e) throw UsageError(fmt::format("--code {}: not in the starter library (see `jishou library list`)", o.code));
  std::cout << fmt::format("library  {} ({} templates)\n", (out / "library").string(), lib.entries.size());
  CaseSpec spec;
  spec.name = o.code;
  spec.seed = o.seed;
  spec.size_m = e->nominal_size_m;
  spec.clutter = true;
  spec.offset = true;
  spec.tolerance_m = lod_tolerance_m(e->lod);
  const BenchCase c = generate_case(load_mesh(lib, *e), spec);
  write_bench_case(c, spec, out / "case");
  std::cout << fmt::format("survey   {} points of {} ({}) on a ridge with roof, 3 mm noise, offset ({:.0f}, {:.0f}, {:.0f}) m\n"
                           "         written to {}\n",
                           c.scan.size(), e->code, e->names.english, c.scan.origin.x(), c.scan.origin.y(),
                           c.scan.origin.z(), (out / "case").string());
  RegistrationSettings rs;
  rs.seed = o.seed;
  rs.up_axis = Eigen::Vector3d::UnitZ();  // library templates stand z up
  rs.acceptance.tolerance_m = spec.tolerance_m;
  RegistrationResult r;
  tbb::task_arena(o.threads > 0 ? o.threads : granted_cpus()).execute([&] { r = register_template(c.templ, c.scan, rs); });
  const double err = r.has_pose ? bench_error_m(c.templ, r.T, *c.truth) : -1;
  std::cout << fmt::format("register {} — {}\n", to_string(r.status), r.reason);
  if (r.has_pose)
    std::cout << fmt::format("         scale {:.4f} {:.4f} {:.4f}, rms {:.2f} mm, error against the truth {:.2f} mm, {:.3f} s\n",
                             r.scale.x(), r.scale.y(), r.scale.z(), r.quality.rms_m * 1000, err * 1000, r.seconds.total);
  nlohmann::json j = registration_json(r);
  j["code"] = e->code;
  j["error_m"] = err;
  j["truth_T"] = matrix_json(*c.truth);
  write_text_atomic(out / "result.json", j.dump(1) + "\n");
  std::cout << fmt::format("result   {}\n", (out / "result.json").string());
  if (o.single) return;

  // The whole-building job: the Gate of Supreme Harmony preset, surveyed, then run on the task graph.
  const SynthReport rep = synth_building(lib, gate_of_supreme_harmony(), out / "taihemen");
  std::cout << fmt::format("\nbuilding {} — {} decorative components, {} detections, {} survey points\n",
                           rep.dir.string(), rep.components, rep.detections, rep.points);
  RunSettings run;
  run.out = out / "results";
  run.library = out / "library";
  run.scorer = truth_scorer_factory();
  run.threads = o.threads;
  run.seed = o.seed;
  run.resume = true;  // running the demo again reuses the finished work
  run.command = "jishou demo";
  run.exports.glb_scan = true;  // the viewer shows the scan under the fits
  const auto summary = run_buildings(resolve_run_inputs(out / "taihemen"), run);
  std::cout << fmt::format("run      {} components: {} placed, {} rejected, {} skipped in {:.1f} s\n",
                           summary["components"].get<int>(), summary["placed"].get<int>(),
                           summary["rejected"].get<int>(), summary["skipped"].get<int>(),
                           summary["seconds"].get<double>());
  if (summary.contains("accuracy"))
    std::cout << fmt::format("truth    {} of {} placed within LoD 300, {} placed more than 2 cm off, {} false placements\n",
                             summary["accuracy"]["placed_within_lod300"].get<int>(),
                             summary["accuracy"]["truth_components"].get<int>(),
                             summary["accuracy"]["misplaced"].get<int>(),
                             summary["accuracy"]["false_placements"].get<int>());
  std::cout << fmt::format("outputs  {0}/taihemen/{{report.html, viewer.html, roof.ifc, roof.city.json, roof.glb, "
                           "placements.json, placements.csv, preview.png}}, {0}/report.html, ledger {0}/ledger.sqlite\n",
                           run.out.string());
}

void setup(CLI::App& app, int&) {
  auto o = std::make_shared<DemoOptions>();
  auto* sub = app.add_subcommand("demo", "The main job on embedded data: one template surveyed and registered, then the "
                                         "Gate of Supreme Harmony synthesised and run");
  sub->add_option("--out", o->out, "Output folder (library, case, result.json)");
  sub->add_option("--code", o->code, "Library code of the template to survey");
  sub->add_option("--seed", o->seed, "Seed of the survey and the registration");
  sub->add_option("--threads", o->threads, "Threads (default: the CPUs granted)")->check(CLI::Range(1, 4096));
  sub->add_flag("--single", o->single, "Only the single-component registration (skip the building run)");
  sub->footer(example("jishou demo --out demo-out"));
  sub->callback([o] { run_demo(*o); });
}

}  // namespace
}  // namespace jishou::cli

JISHOU_REGISTER_COMMAND(100, jishou::cli::setup);
