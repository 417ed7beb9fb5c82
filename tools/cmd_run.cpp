// `jishou run` (buildings and complexes through the flow graph) and `jishou status` (a run folder).
#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <iostream>

#include "synth/truth_scoring.hpp"
#include "engine/backend_choice.hpp"
#include "library/error.hpp"
#include "library/log.hpp"
#include "scheduler/cluster_run.hpp"
#include "scheduler/run.hpp"
#include "tools/cluster_report.hpp"
#include "tools/command_registry.hpp"
#include "tools/library_choice.hpp"

namespace jishou::cli {
namespace {

std::atomic<bool> g_cancel{false};
std::atomic<int> g_signal{0};

extern "C" void on_signal(int sig) {
  g_signal = sig;
  g_cancel = true;
}

struct RunOptions {
  std::string input, out, library, shard, backend = "cpu", detect = "auto";
  int threads = 0, buildings_in_flight = 2, components_in_flight = 0;
  double template_cache_mb = RunSettings{}.template_cache_mb;
  std::uint64_t seed = 1;
  bool resume = false, json = false, no_preview = false, no_ridge_infill = false, force = false;
  bool ifc_baked = false, glb_scan = false, no_viewer = false;
  double threshold = 0.5;
  int top_n = 3;
};

void run(const RunOptions& o, int& exit_code, const std::string& command) {
  RunSettings st;
  st.out = o.out;
  st.library = library_dir_or_starter(o.library);
  st.scorer = truth_scorer_factory();  // synthetic buildings (truth.json) get their accuracy
  st.threads = o.threads;
  st.backend = parse_backend(o.backend);
  st.detect = detect_source_from_string(o.detect);
  st.resume = o.resume;
  st.force = o.force;
  st.seed = o.seed;
  st.rule.threshold = o.threshold;
  st.rule.top_n = o.top_n;
  st.buildings_in_flight = o.buildings_in_flight;
  st.components_in_flight = o.components_in_flight;
  st.template_cache_mb = o.template_cache_mb;
  st.preview = !o.no_preview;
  st.exports.ifc_baked = o.ifc_baked;
  st.exports.glb_scan = o.glb_scan;
  st.exports.viewer = !o.no_viewer;
  st.ridge_infill.enabled = !o.no_ridge_infill;
  st.command = command;
  st.cancel = &g_cancel;
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  double last_line = -1;
  st.progress = [&](const RunProgress& p) {
    const double rate = p.seconds > 0 ? double(p.components_done) / p.seconds : 0;
    const double eta = rate > 0 ? double(p.components_total - p.components_done) / rate : 0;
    const std::string line = fmt::format("buildings {}/{}  components {}/{}  {:.1f}/s  ETA {:.0f} s", p.buildings_done,
                                         p.buildings_total, p.components_done, p.components_total, rate, eta);
    if (tty) {
      std::fprintf(stderr, "\r\033[K%s", line.c_str());
      if (p.buildings_done == p.buildings_total && !p.last_building.empty()) std::fprintf(stderr, "\n");
      std::fflush(stderr);
    } else if (!p.last_building.empty() || p.seconds - last_line >= 10) {
      last_line = p.seconds;
      log_info("{}{}", line, p.last_building.empty() ? "" : "  (finished " + p.last_building + ")");
    }
  };
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGUSR1, on_signal);  // Slurm's warning before the time limit (--signal=B:USR1@120)
  nlohmann::ordered_json s;
  if (!o.shard.empty()) {  // a cluster task: its shard of DIR's plan, results in DIR/cluster/task-I.json
    const ShardRunResult r = run_shard(o.input, st, parse_shard(o.shard));
    s = r.summary;
    exit_code = r.exit_code;
  } else {
    s = run_buildings(resolve_run_inputs(o.input), st);
  }
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  std::signal(SIGUSR1, SIG_DFL);
  if (o.json) {
    std::cout << s.dump(1) << "\n";
  } else {
    std::cout << fmt::format("{}: {} buildings, {} components: {} placed, {} rejected, {} skipped ({:.1f} s, {:.2f} components/s)\n",
                             s["status"].get<std::string>(), s["buildings"].get<int>(), s["components"].get<int>(),
                             s["placed"].get<int>(), s["rejected"].get<int>(), s["skipped"].get<int>(),
                             s["seconds"].get<double>(), s["components_per_second"].get<double>());
    if (s.contains("accuracy")) {
      const auto& a = s["accuracy"];
      std::cout << fmt::format("truth: {} of {} placed within LoD 300 ({:.1f} %), {} misplaced, {} false placements, {} missed\n",
                               a["placed_within_lod300"].get<int>(), a["truth_components"].get<int>(),
                               100 * a["fraction_within_lod300"].get<double>(), a["misplaced"].get<int>(),
                               a["false_placements"].get<int>(), a["missed"].get<int>());
    }
  }
  // Buildings that could not be loaded: named on stderr, and the exit status says so (65 bad input,
  // 75 when every one of them is retryable). A cluster task keeps its own exit code (gather lists them).
  for (const auto& f : s["failed_buildings"])
    log_error("building {} failed: {}", f["building"].get<std::string>(), f["error"].get<std::string>());
  if (o.shard.empty() && exit_code == 0) exit_code = run_exit_code(s);
  if (s["status"] == "cancelled" && !o.shard.empty()) {
    log_warn("task cancelled{}; its results are in the task file, exit {} (run it again to continue)",
             g_signal ? fmt::format(" by signal {}", g_signal.load()) : "", exit_code);
  } else if (s["status"] == "cancelled") {
    log_warn("run cancelled{}: {} component{} finished in this run saved in the ledger; continue it with --resume",
             g_signal ? fmt::format(" by signal {}", g_signal.load()) : "", s.value("components_computed", 0),
             s.value("components_computed", 0) == 1 ? "" : "s");
    exit_code = 128 + (g_signal ? g_signal.load() : SIGINT);
  }
}

void status(const std::string& dir, bool json, int& exit_code) {
  if (is_cluster_run(dir)) {  // tasks pending, running, done, failed (from the task files and squeue)
    print_cluster_status(dir, json);
    return;
  }
  const nlohmann::ordered_json s = run_status(dir);
  exit_code = run_exit_code(s);  // a run with failed buildings is not a success
  if (json) {
    std::cout << s.dump(1) << "\n";
    return;
  }
  for (const auto& r : s["runs"])
    std::cout << fmt::format("run {:>3}  {:<9}  threads {}{}\n", r["id"].get<long long>(), r["status"].get<std::string>(),
                             r["threads"].get<int>(), r["resumed"].get<bool>() ? "  (resumed)" : "");
  for (const auto& b : s["buildings"])
    std::cout << fmt::format("{:<24} {:<8} {:>3}/{:<3} finished  placed {:>3}  rejected {:>3}  skipped {:>3}\n",
                             b["id"].get<std::string>(), b["status"].get<std::string>(),
                             b["finished_components"].get<int>(), b["components"].get<int>(), b["placed"].get<int>(),
                             b["rejected"].get<int>(), b["skipped"].get<int>());
  const auto& t = s["summary"];
  std::cout << fmt::format("buildings: {} done, {} failed, {} pending; components {}/{} finished\n",
                           t["buildings_done"].get<int>(), t["buildings_failed"].get<int>(),
                           t["buildings_pending"].get<int>(), t["components_finished"].get<int>(),
                           t["components"].get<int>());
  for (const auto& f : s["failed_buildings"])
    std::cout << fmt::format("failed: {}: {}\n", f["building"].get<std::string>(), f["error"].get<std::string>());
}

void setup(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<RunOptions>();
  auto* sub = app.add_subcommand("run", "Place every detected component of a building or a complex (flow graph, ledger, resume)");
  sub->add_option("input", o->input, "A building folder (building.toml) or a complex manifest (TOML)")->required();
  sub->add_option("--out", o->out, "Output folder: OUT/<building-id>/ and the ledger")->required();
  sub->add_option("--library", o->library, "Library folder (default: the starter library)");
  sub->add_option("--threads", o->threads, "Threads (default: the CPUs granted)")->check(CLI::Range(1, 4096));
  sub->add_flag("--resume", o->resume, "Continue the run in OUT: redo only what is not finished");
  sub->add_flag("--json", o->json, "Print the summary as JSON on stdout");
  sub->add_flag("--force", o->force, "Write into a non-empty OUT that holds no run of jishou (over files of the same names)");
  sub->add_option("--seed", o->seed, "Random seed of the registrations");
  sub->add_option("--threshold", o->threshold, "Confidence rule: register only the top type at or above this")
      ->check(CLI::Range(0.0, 1.0));
  sub->add_option("--top-n", o->top_n, "Confidence rule: types tried below the threshold")->check(CLI::Range(1, 20));
  sub->add_option("--buildings-in-flight", o->buildings_in_flight, "Buildings loaded at once (memory bound)")
      ->check(CLI::Range(1, 64));
  sub->add_option("--components-in-flight", o->components_in_flight, "Components registering at once (default 2 × threads)")
      ->check(CLI::Range(1, 4096));
  sub->add_option("--template-cache-mb", o->template_cache_mb,
                  "Template models held at most, MB (least recently used dropped and rebuilt identically; 0 = unbounded)")
      ->check(CLI::Range(0.0, 1e6));
  sub->add_option("--backend", o->backend, "FPFH, matching and scoring on: cpu (oneTBB), opencl, auto")
      ->check(CLI::IsMember({"cpu", "opencl", "auto"}));
  sub->add_option("--detect", o->detect,
                  "Detections from: given (detections.json), photos, cloud (the roof stage), auto (photos, else given, "
                  "else cloud)")
      ->check(CLI::IsMember({"given", "photos", "cloud", "auto"}));
  sub->add_flag("--no-preview", o->no_preview, "Do not render preview.png");
  sub->add_flag("--ifc-baked", o->ifc_baked,
                "roof.ifc: each component's transformed mesh instead of a mapped template (viewers that ignore "
                "non-uniform mapped scale)");
  sub->add_flag("--glb-scan", o->glb_scan, "roof.glb (and viewer.html): the scan as points too, decimated");
  sub->add_flag("--no-viewer", o->no_viewer, "Do not write viewer.html (it needs the web assets scripts/setup.sh builds)");
  sub->add_flag("--no-ridge-infill", o->no_ridge_infill,
                "Do not infer zou shou the detections miss where the ridge row rule puts one");
  sub->add_option("--shard", o->shard, "I/N: run shard I of the cluster plan in OUT (a Slurm array task; see jishou submit)");
  sub->footer(example("jishou run taihemen --out results   (after: jishou synth --preset taihemen --out taihemen)\n  "
                      "jishou run site/complex.toml --out results --threads 2 --json"));
  std::string command = "jishou run";
  sub->callback([o, &exit_code, sub] {
    std::string cmd = "jishou run " + o->input + " --out " + o->out + (o->resume ? " --resume" : "") +
                      (o->shard.empty() ? "" : " --shard " + o->shard);
    (void)sub;
    run(*o, exit_code, cmd);
  });

  auto dir = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto* st = app.add_subcommand("status", "Summarise a run folder from its ledger (a cluster run: its tasks)");
  st->add_option("dir", *dir, "The --out folder of a run")->required();
  st->add_flag("--json", *json, "Print as JSON");
  st->footer(example("jishou status results"));
  st->callback([dir, json, &exit_code] { status(*dir, *json, exit_code); });
}

}  // namespace
}  // namespace jishou::cli

JISHOU_REGISTER_COMMAND(310, jishou::cli::setup);
