// `jishou register`: fits one template (mesh file or library code) into a scan cloud.
#include <fmt/format.h>
#include <oneapi/tbb/task_arena.h>

#include <filesystem>
#include <iostream>

#include "engine/cloud_io.hpp"
#include "engine/registration.hpp"
#include "library/cpus.hpp"
#include "library/error.hpp"
#include "library/log.hpp"
#include "library/mesh_io.hpp"
#include "engine/backend_choice.hpp"
#include "tools/command_registry.hpp"
#include "tools/registration_report.hpp"
#include "tools/template_source.hpp"

namespace jishou::cli {
namespace {

struct RegisterOptions {
  std::string templ, library, scan, up_axis;
  bool json = false;
  int threads = 0;
  std::uint64_t seed = 1;
  double tolerance = 0.02;
  std::string backend = "cpu";
};

// Exit 65 when the scan cannot be fitted at all (degenerate: too few points, no 3D shape).
void run(const RegisterOptions& o, int& exit_code) {
  const TemplateSource src = resolve_template(o.templ, o.library);
  const Cloud scan = read_cloud(o.scan);
  RegistrationSettings rs;
  rs.seed = o.seed;
  rs.scale_prior = src.scale_prior;
  rs.acceptance.tolerance_m = src.tolerance_m > 0 ? src.tolerance_m : o.tolerance;
  if (!o.up_axis.empty()) rs.up_axis = parse_axis(o.up_axis, "--up-axis");
  else if (src.up_axis) rs.up_axis = src.up_axis;
  const std::unique_ptr<ComputeBackend> backend = make_backend(parse_backend(o.backend));
  rs.backend = backend.get();
  rs.diagnostics = true;
  RegistrationResult r;
  tbb::task_arena arena(o.threads > 0 ? o.threads : granted_cpus());
  arena.execute([&] { r = register_template(src.mesh, scan, rs); });
  if (r.status == FitStatus::degenerate) {
    log_error("{}: {}", o.scan, r.reason);
    exit_code = int(ExitCode::data);
  }
  if (o.json) {
    nlohmann::json j = registration_json(r);
    j["template"] = src.label;
    j["scan"] = o.scan;
    j["seed"] = o.seed;
    j["tolerance_m"] = rs.acceptance.tolerance_m;
    j["backend"] = backend->name();
    std::cout << j.dump(1) << "\n";
    return;
  }
  std::cout << fmt::format("template {}\nscan     {} ({} points)\nstatus   {} — {}\n", src.label, o.scan, scan.size(),
                           to_string(r.status), r.reason);
  if (r.has_pose) {
    std::cout << "T (template → world, row-major)\n";
    for (int i = 0; i < 4; ++i)
      std::cout << fmt::format("  {:>16.9f} {:>16.9f} {:>16.9f} {:>18.6f}\n", r.T(i, 0), r.T(i, 1), r.T(i, 2), r.T(i, 3));
    std::cout << fmt::format("scale    {:.5f} {:.5f} {:.5f}\nrms_m    {:.5f}\ncoverage {:.3f}\n", r.scale.x(),
                             r.scale.y(), r.scale.z(), r.quality.rms_m, r.quality.coverage);
  }
  std::cout << fmt::format("seconds  {:.3f} (sampling {:.3f}, features {:.3f}, coarse {:.3f}, fine {:.3f})\n",
                           r.seconds.total, r.seconds.sampling, r.seconds.features, r.seconds.coarse, r.seconds.fine);
}

void setup(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<RegisterOptions>();
  auto* sub = app.add_subcommand("register", "Fit a template (mesh file or library code) into a scan cloud");
  sub->add_option("--template", o->templ, "Template: a mesh file (.ply .obj .stl .off .glb) or a library code")
      ->required();
  sub->add_option("--library", o->library, "Library folder (default: the starter library built into jishou)");
  sub->add_option("--scan", o->scan, "Scan cloud (.ply .pcd .las .xyz .pts), survey coordinates")->required();
  sub->add_flag("--json", o->json, "Print the result as JSON");
  sub->add_option("--seed", o->seed, "Random seed");
  sub->add_option("--threads", o->threads, "Threads (default: the CPUs granted)")->check(CLI::Range(1, 4096));
  sub->add_option("--tolerance", o->tolerance, "Acceptance tolerance in metres for a mesh file (a code uses its LoD)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--backend", o->backend, "FPFH, matching and scoring on: cpu (oneTBB), opencl, auto")
      ->check(CLI::IsMember({"cpu", "opencl", "auto"}));
  sub->add_option("--up-axis", o->up_axis, "Template axis that stands upright (x, y, z, -x, …): up prior");
  sub->footer(example("jishou register --template DHRDEWS01 --scan crop.ply --json\n  "
                      "jishou register --template ../shared/bench/cases/pub01_beast_d_clean/template.ply "
                      "--scan ../shared/bench/cases/pub01_beast_d_clean/scan.ply"));
  sub->callback([o, &exit_code] { run(*o, exit_code); });
}

}  // namespace
}  // namespace jishou::cli

JISHOU_REGISTER_COMMAND(200, jishou::cli::setup);
