// End-to-end registration benchmarks (not Google Benchmark: whole registrations, printed as tables
// and written as JSON with a schema version). Three parts, each skipped with a message when its
// data is absent:
//   cases   — shared/bench/cases at 1 and 2 threads: success, median error, time, stage breakdown;
//   bunny   — Stanford's bunny reconstruction fitted into the 10 real range scans, each under a known
//             similarity (isotropic, and a per-axis one), error per scan against gt_poses.txt;
//   seed    — the seed's experiment: templates diluted to 1,000 / 2,500 / 5,000 / 10,000 points;
//   backends — the cases at 2 threads with --backend cpu, opencl and auto in one run: whole-bench
//             time as a ratio to the CPU path (issue 4's ≤ 1.2× goal), programs built beforehand.
// Usage: registration_bench [--shared DIR] [--json FILE] [--parts cases,bunny,seed,backends]
#include <oneapi/tbb/task_arena.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include <fmt/format.h>

#include "engine/bench_case.hpp"
#include "engine/cloud_io.hpp"
#include "engine/registration.hpp"
#include "engine/backend_choice.hpp"
#include "library/atomic_file.hpp"
#include "library/median.hpp"
#include "library/cpus.hpp"
#include "synth/range_scan_cases.hpp"

namespace fs = std::filesystem;
using namespace jishou;

namespace {

RegistrationResult run(const Mesh& m, const Cloud& scan, const RegistrationSettings& rs, int threads) {
  RegistrationResult r;
  tbb::task_arena(threads).execute([&] { r = register_template(m, scan, rs); });
  return r;
}

nlohmann::json part_cases(const fs::path& dir) {
  nlohmann::json out = nlohmann::json::array();
  std::vector<BenchCase> cases;
  for (const auto& d : list_bench_cases(dir)) cases.push_back(load_bench_case(d));
  std::cout << fmt::format("\n== cases: {} ({} cases) ==\n{:>8} {:>9} {:>12} {:>12} {:>10} {:>10} {:>10} {:>10}\n", dir.string(),
                           cases.size(), "threads", "success", "median_mm", "median_s", "sampling", "features", "coarse", "fine");
  double base = 0;
  for (int threads : {1, 2}) {
    std::vector<double> err, secs, st[4];
    int ok = 0;
    for (const auto& c : cases) {
      RegistrationSettings rs;
      rs.acceptance.tolerance_m = c.tolerance_m;
      rs.up_any_axis = true;
      const auto r = run(c.templ, c.scan, rs, threads);
      const double e = r.has_pose && c.truth ? bench_error_m(c.templ, r.T, *c.truth) : INFINITY;
      ok += e < c.tolerance_m;
      err.push_back(e);
      secs.push_back(r.seconds.total);
      st[0].push_back(r.seconds.sampling);
      st[1].push_back(r.seconds.features);
      st[2].push_back(r.seconds.coarse);
      st[3].push_back(r.seconds.fine);
    }
    if (threads == 1) base = median(secs);
    std::cout << fmt::format("{:>8} {:>5}/{:<3} {:>12.2f} {:>12.4f} {:>10.4f} {:>10.4f} {:>10.4f} {:>10.4f}   ({:.2f}x the 1-thread median)\n",
                             threads, ok, cases.size(), median(err) * 1000, median(secs), median(st[0]), median(st[1]),
                             median(st[2]), median(st[3]), base / std::max(1e-9, median(secs)));
    out.push_back({{"threads", threads}, {"success", ok}, {"cases", cases.size()}, {"median_error_m", median(err)},
                   {"median_seconds", median(secs)},
                   {"median_stage_seconds",
                    {{"sampling", median(st[0])}, {"features", median(st[1])}, {"coarse", median(st[2])}, {"fine", median(st[3])}}}});
  }
  return out;
}

nlohmann::json part_bunny(const fs::path& dir) {
  nlohmann::json out = nlohmann::json::array();
  const auto cases = bunny_range_cases(dir);
  const double size = cases.empty() ? 0 : cases.front().c.tolerance_m / 0.02;
  std::cout << fmt::format("\n== bunny: reference bun_zipper_res3 ({:.3f} m) into the 10 real range scans ==\n"
                           "success: error < 2 % of the bunny's size ({:.1f} mm); the scan is moved by a known similarity\n"
                           "{:<12} {:>6} {:>8} {:>10} {:>10} {:>8}\n",
                           size, 20 * size, "scan", "kind", "points", "error_mm", "status", "seconds");
  for (const RangeScanCase& rc : cases) {
    const BenchCase& c = rc.c;
    RegistrationSettings rs;
    rs.acceptance.tolerance_m = c.tolerance_m;
    rs.scale = ScaleSettings{};
    const auto r = run(c.templ, c.scan, rs, 2);
    const double e = r.has_pose ? bench_error_m(c.templ, r.T, *c.truth) : INFINITY;
    const std::string scan = c.name.substr(0, c.name.rfind('-'));
    std::cout << fmt::format("{:<12} {:>6} {:>8} {:>10.2f} {:>10} {:>8.3f}{}\n", scan, rc.anisotropic ? "aniso" : "iso",
                             c.scan.size(), e * 1000, to_string(r.status), r.seconds.total, e < c.tolerance_m ? "" : "   <- miss");
    out.push_back({{"scan", scan}, {"anisotropic", rc.anisotropic}, {"scale", rc.scale}, {"error_m", std::isfinite(e) ? e : -1.0},
                   {"success", e < c.tolerance_m}, {"status", to_string(r.status)}, {"seconds", r.seconds.total}});
  }
  return out;
}

nlohmann::json part_seed(const fs::path& dir) {
  nlohmann::json out = nlohmann::json::array();
  std::vector<BenchCase> cases;
  for (const auto& d : list_bench_cases(dir)) cases.push_back(load_bench_case(d));
  std::cout << "\n== seed check: template diluted to N points (the seed: error < 0.02 m, < 5 s per component) ==\n"
            << fmt::format("{:>8} {:>9} {:>12} {:>10} {:>10}\n", "points", "success", "median_mm", "median_s", "max_s");
  for (std::size_t n : {1000u, 2500u, 5000u, 10000u}) {
    std::vector<double> err, secs;
    int ok = 0;
    for (const auto& c : cases) {
      TemplateSettings ts;
      ts.dense_points = n;
      RegistrationSettings rs;
      rs.acceptance.tolerance_m = c.tolerance_m;
      rs.up_any_axis = true;
      const auto t0 = std::chrono::steady_clock::now();
      RegistrationResult r;
      tbb::task_arena(2).execute([&] { r = register_template(*prepare_template(c.templ, ts), c.scan, rs); });
      const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double e = r.has_pose && c.truth ? bench_error_m(c.templ, r.T, *c.truth) : INFINITY;
      ok += e < c.tolerance_m;
      err.push_back(e);
      secs.push_back(sec);
    }
    std::cout << fmt::format("{:>8} {:>5}/{:<3} {:>12.2f} {:>10.3f} {:>10.3f}\n", n, ok, cases.size(), median(err) * 1000,
                             median(secs), *std::max_element(secs.begin(), secs.end()));
    out.push_back({{"points", n}, {"success", ok}, {"median_error_m", median(err)}, {"median_seconds", median(secs)}});
  }
  return out;
}

nlohmann::json part_backends(const fs::path& dir) {
  std::vector<BenchCase> cases;
  for (const auto& d : list_bench_cases(dir)) cases.push_back(load_bench_case(d));
  std::cout << fmt::format("\n== backends: {} cases, 2 threads ==\n{:<56} {:>9} {:>12} {:>10} {:>12} {:>9}\n", cases.size(),
                           "backend", "success", "median_mm", "total_s", "setup_s", "vs cpu");
  nlohmann::json out = nlohmann::json::array();
  double cpu_total = 0;
  for (BackendKind kind : {BackendKind::cpu, BackendKind::opencl, BackendKind::automatic}) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto backend = make_backend(kind);  // builds the programs (cached by PoCL across processes)
    const double setup = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::vector<double> err;
    int ok = 0;
    const auto t1 = std::chrono::steady_clock::now();
    for (const auto& c : cases) {
      RegistrationSettings rs;
      rs.acceptance.tolerance_m = c.tolerance_m;
      rs.up_any_axis = true;
      rs.backend = backend.get();
      const auto r = run(c.templ, c.scan, rs, 2);
      const double e = r.has_pose && c.truth ? bench_error_m(c.templ, r.T, *c.truth) : INFINITY;
      ok += e < c.tolerance_m;
      err.push_back(e);
    }
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    if (kind == BackendKind::cpu) cpu_total = total;
    std::cout << fmt::format("{:<56} {:>5}/{:<3} {:>12.2f} {:>10.3f} {:>12.3f} {:>8.2f}x\n", backend->name(), ok, cases.size(),
                             median(err) * 1000, total, setup, total / std::max(1e-9, cpu_total));
    out.push_back({{"backend", backend->name()}, {"success", ok}, {"median_error_m", median(err)}, {"total_seconds", total},
                   {"setup_seconds", setup}, {"ratio_to_cpu", total / std::max(1e-9, cpu_total)}});
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path shared = fs::path(JISHOU_SHARED_DIR_DEFAULT);
  std::string json_path, parts = "cases,bunny,seed,backends";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--shared") shared = argv[i + 1];
    else if (a == "--json") json_path = argv[i + 1];
    else if (a == "--parts") parts = argv[i + 1];
    else {
      std::cerr << "usage: registration_bench [--shared DIR] [--json FILE] [--parts cases,bunny,seed,backends]\n";
      return 2;
    }
  }
  std::cout << fmt::format("registration_bench: {} CPUs granted, hardware threads {}\n", granted_cpus(),
                           std::thread::hardware_concurrency());
  nlohmann::json doc = {{"schema", "jishou-registration-bench-1"}, {"cpus", granted_cpus()}};
  const fs::path cases = shared / "bench" / "cases", bunny = shared / "data" / "stanford-bunny-range-scans";
  try {
    if (parts.find("cases") != std::string::npos) {
      if (fs::is_directory(cases)) doc["cases"] = part_cases(cases);
      else std::cout << "cases: " << cases << " not found, skipped\n";
    }
    if (parts.find("bunny") != std::string::npos) {
      if (fs::is_directory(bunny)) doc["bunny"] = part_bunny(bunny);
      else std::cout << "bunny: " << bunny << " not found, skipped\n";
    }
    if (parts.find("seed") != std::string::npos) {
      if (fs::is_directory(cases)) doc["seed"] = part_seed(cases);
      else std::cout << "seed: " << cases << " not found, skipped\n";
    }
    if (parts.find("backends") != std::string::npos) {
      if (fs::is_directory(cases)) doc["backends"] = part_backends(cases);
      else std::cout << "backends: " << cases << " not found, skipped\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "registration_bench: " << e.what() << "\n";
    return 1;
  }
  if (!json_path.empty()) write_text_atomic(json_path, doc.dump(1) + "\n");
  return 0;
}
