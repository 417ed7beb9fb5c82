// `jishou submit` (a complex as a Slurm array job, or its failed tasks again) and `jishou gather`
// (the task files into the run's ledger and summary).
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "library/error.hpp"
#include "library/log.hpp"
#include "scheduler/cluster_run.hpp"
#include "tools/cluster_report.hpp"
#include "tools/command_registry.hpp"

namespace jishou::cli {

void print_cluster_status(const std::string& dir, bool json) {
  const nlohmann::ordered_json s = cluster_status(dir);
  if (json) {
    std::cout << s.dump(1) << "\n";
    return;
  }
  const auto& c = s["summary"];
  std::cout << fmt::format("cluster run {}: {} tasks: {} pending, {} running, {} done, {} failed", s["name"].get<std::string>(),
                           s["shards"].get<int>(), c["pending"].get<int>(), c["running"].get<int>(), c["done"].get<int>(),
                           c["failed"].get<int>());
  if (c["unknown"].get<int>() > 0)
    std::cout << fmt::format(", {} unknown (queue: {})", c["unknown"].get<int>(), s["queue"].get<std::string>());
  std::cout << "\n";
  for (const auto& t : s["tasks"]) {
    const auto& ids = t["buildings"];
    std::string names;
    for (const auto& id : ids) {
      if (!names.empty()) names += ' ';
      names += id.get<std::string>();
    }
    std::cout << fmt::format("task {:>4}  {:<8} job {:<12} attempts {:<2} buildings {}/{}  components {:<5} {}\n",
                             t["shard"].get<int>(), t["state"].get<std::string>(), t["job"].get<std::string>(),
                             t["attempts"].get<std::size_t>(), t["buildings_finished"].get<int>(), ids.size(),
                             t["components_finished"].get<int>(), names);
  }
}

namespace {

struct SubmitOptions {
  std::string manifest, out, resubmit, library, partition, time, job_name = "jishou";
  int shards = 0, cpus = 4, throttle = 0;
  bool dry_run = false, json = false;
};

void print_submit(const SubmitResult& r, const SubmitOptions& o) {
  if (!r.note.empty()) log_info("{}", r.note);
  if (o.json) {
    nlohmann::ordered_json j = {{"shards", r.shards},
                                {"max_array_size", r.max_array_size},
                                {"commands", r.commands},
                                {"job_ids", r.job_ids},
                                {"dry_run", o.dry_run}};
    if (o.dry_run) j["script"] = r.script;
    std::cout << j.dump(1) << "\n";
    return;
  }
  if (o.dry_run) {
    if (o.resubmit.empty()) std::cout << r.script;
    std::cout << fmt::format("# {} shard(s) {}; submit with:\n", r.shards.size(), o.resubmit.empty() ? "planned" : "to resubmit");
    for (const auto& c : r.commands) std::cout << "# " << shell_join(c) << "\n";
    return;
  }
  for (const auto& id : r.job_ids) std::cout << id << "\n";
  if (r.job_ids.empty()) log_info("nothing submitted");
}

void setup(CLI::App& app, int&) {
  auto o = std::make_shared<SubmitOptions>();
  auto* sub = app.add_subcommand("submit", "Run a complex on a Slurm cluster: shard it, write the array script, sbatch it");
  sub->add_option("manifest", o->manifest, "A complex manifest (TOML) or a building folder");
  sub->add_option("--out", o->out, "Output folder (on a filesystem every node sees): OUT/<building-id>/, OUT/cluster/");
  sub->add_option("--resubmit-failed", o->resubmit, "Resubmit only the failed tasks of the cluster run in this folder")
      ->excludes("manifest")
      ->excludes("--out");
  sub->add_option("--shards", o->shards, "Array tasks (default: one per building), balanced by cloud size")
      ->check(CLI::Range(1, 1000000));
  sub->add_option("--partition", o->partition, "Slurm partition (default: the cluster's default)");
  auto* cpus = sub->add_option("--cpus-per-task", o->cpus, "CPUs of each task: its oneTBB threads (default 4)")
                   ->check(CLI::Range(1, 4096));
  sub->add_option("--throttle", o->throttle, "Tasks of the array running at once (%K; default: no limit)")
      ->check(CLI::Range(0, 1000000));
  auto* time = sub->add_option("--time", o->time, "Time limit of each task (e.g. 4:00:00); USR1 two minutes before");
  sub->add_option("--job-name", o->job_name, "Slurm job name");
  sub->add_flag("--dry-run", o->dry_run, "Print the script and the sbatch commands; write and submit nothing");
  sub->add_flag("--json", o->json, "Print the submission as JSON");
  // Options of every task's `jishou run` (forwarded only when given, so run's defaults stay in one place).
  struct Forward {
    Forward(const char* f, CLI::Validator c, bool is_a_flag = false) : flag(f), check(std::move(c)), is_flag(is_a_flag) {}
    const char* flag;
    CLI::Validator check;
    bool is_flag = false;
    std::string value;
    bool on = false;
    CLI::Option* opt = nullptr;
  };
  auto fwd = std::make_shared<std::vector<Forward>>(std::vector<Forward>{  // not resized: options keep pointers
      {"--library", CLI::ExistingDirectory},
      {"--seed", CLI::Validator(
                     [](std::string& v) {
                       return !v.empty() && v.size() < 20 && v.find_first_not_of("0123456789") == std::string::npos
                                  ? std::string()
                                  : "an unsigned integer";
                     },
                     "UINT")},
      {"--threshold", CLI::Range(0.0, 1.0)},
      {"--top-n", CLI::Range(1, 20)},
      {"--buildings-in-flight", CLI::Range(1, 64)},
      {"--components-in-flight", CLI::Range(1, 4096)},
      {"--backend", CLI::IsMember({"cpu", "opencl", "auto"})},
      {"--detect", CLI::IsMember({"given", "photos", "cloud", "auto"})},
      {"--no-preview", CLI::Validator(), true},
      {"--ifc-baked", CLI::Validator(), true},
      {"--glb-scan", CLI::Validator(), true},
      {"--no-viewer", CLI::Validator(), true}});
  for (auto& f : *fwd) {
    const std::string what = fmt::format("As jishou run {}, for every task", f.flag);
    if (f.is_flag) f.opt = sub->add_flag(f.flag, f.on, what);
    else f.opt = sub->add_option(f.flag, f.value, what)->check(f.check);
    f.opt->excludes("--resubmit-failed");
  }
  cpus->excludes("--resubmit-failed");
  time->excludes("--resubmit-failed");
  sub->footer(example("jishou submit site/complex.toml --out /shared/results --partition cpu --cpus-per-task 16 "
                      "--throttle 50 --time 4:00:00\n  jishou submit site/complex.toml --out results --dry-run\n  "
                      "jishou submit --resubmit-failed /shared/results"));
  sub->callback([o, fwd] {
    if (!o->resubmit.empty()) {
      print_submit(resubmit_failed(o->resubmit, o->throttle, o->dry_run), *o);
      return;
    }
    if (o->manifest.empty() || o->out.empty())
      throw UsageError("submit: give MANIFEST and --out DIR (or --resubmit-failed DIR)");
    SubmitSettings s;
    s.manifest = o->manifest;
    s.out = o->out;
    s.shards = o->shards;
    s.throttle = o->throttle;
    s.dry_run = o->dry_run;
    s.script.job_name = o->job_name;
    s.script.partition = o->partition;
    s.script.cpus_per_task = o->cpus;
    s.script.time = o->time;
    for (const auto& f : *fwd) {
      if (f.opt->count() == 0) continue;
      s.run_flags.push_back(f.flag);
      if (f.is_flag) continue;
      // The tasks start in sbatch's working folder: paths go absolute.
      s.run_flags.push_back(std::string(f.flag) == "--library" ? std::filesystem::absolute(f.value).string() : f.value);
    }
    print_submit(submit_cluster_run(s), *o);
  });

  auto dir = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto* g = app.add_subcommand("gather", "Collect a cluster run's task results into its ledger and summary");
  g->add_option("dir", *dir, "The --out folder of `jishou submit`")->required();
  g->add_flag("--json", *json, "Print the summary as JSON");
  g->footer(example("jishou gather /shared/results   (then: jishou submit --resubmit-failed /shared/results)"));
  g->callback([dir, json] {
    const nlohmann::ordered_json s = gather_cluster_run(*dir);
    if (*json) {
      std::cout << s.dump(1) << "\n";
      return;
    }
    const auto& t = s["tasks"];
    std::cout << fmt::format("{}: {} of {} buildings finished, {} components: {} placed, {} rejected, {} skipped\n",
                             s["status"].get<std::string>(), s["buildings_finished"].get<int>(), s["buildings"].get<int>(),
                             s["components"].get<int>(), s["placed"].get<int>(), s["rejected"].get<int>(),
                             s["skipped"].get<int>());
    std::cout << fmt::format("tasks: {} done, {} running, {} pending, {} failed, {} unknown\n", t["done"].get<int>(),
                             t["running"].get<int>(), t["pending"].get<int>(), t["failed"].get<int>(),
                             t["unknown"].get<int>());
    if (s.contains("accuracy")) {
      const auto& a = s["accuracy"];
      std::cout << fmt::format("truth: {} of {} placed within LoD 300 ({:.1f} %)\n", a["placed_within_lod300"].get<int>(),
                               a["truth_components"].get<int>(), 100 * a["fraction_within_lod300"].get<double>());
    }
    for (const auto& b : s["failed_buildings"])
      std::cout << fmt::format("failed: {} (task {}): {}\n", b["id"].get<std::string>(), b["shard"].get<int>(),
                               b["reason"].get<std::string>());
    std::cout << fmt::format("ledger {}/ledger.sqlite, summary {}/summary.json\n", s["out"].get<std::string>(),
                             s["out"].get<std::string>());
  });
}

}  // namespace
}  // namespace jishou::cli

JISHOU_REGISTER_COMMAND(320, jishou::cli::setup);
