// `jishou roof BUILDING_DIR|CLOUD`: the cloud-only roof stage — the roof model fitted to the
// survey and its components found by the slot rules — written as roof.json and
// cloud_detections.json (the detections schema), or printed.
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "engine/cloud_io.hpp"
#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "library/log.hpp"
#include "roof/roof_finder.hpp"
#include "scheduler/building_input.hpp"
#include "scheduler/cloud_detections.hpp"
#include "tools/command_registry.hpp"
#include "tools/library_choice.hpp"

namespace {
namespace fs = std::filesystem;

struct RoofOptions {
  std::string input, roof_type, out, library;
  bool json = false;
};

void run_roof(const RoofOptions& o, int& exit_code) {
  fs::path cloud_file = o.input;
  std::string roof_type = o.roof_type;
  std::error_code ec;
  if (fs::is_directory(o.input, ec)) {
    const jishou::BuildingInput b = jishou::load_building(o.input);
    cloud_file = b.cloud;
    if (roof_type.empty()) roof_type = b.roof_type;
  }
  const jishou::Library lib = jishou::cli::open_library_or_starter(o.library);
  const jishou::Cloud cloud = jishou::read_cloud(cloud_file);
  jishou::RoofFinderSettings st = jishou::roof_finder_settings(lib, roof_type);
  const jishou::RoofFinding f = jishou::find_roof(cloud, st);
  if (!f.fit.warning.empty()) jishou::log_warn("{}: {}", cloud_file.string(), f.fit.warning);
  for (const auto& a : f.search.anomalies) jishou::log_warn("{}: {}", cloud_file.string(), a);
  const nlohmann::ordered_json roof = jishou::roof_finding_json(f);
  const nlohmann::ordered_json det = jishou::cloud_detections_json(jishou::cloud_detections(f));
  if (!o.out.empty()) {
    fs::create_directories(o.out);
    jishou::write_text_atomic(fs::path(o.out) / "roof.json", roof.dump(1) + "\n");
    if (f.status == jishou::RoofFindingStatus::found)
      jishou::write_text_atomic(fs::path(o.out) / "cloud_detections.json", det.dump(1) + "\n");
  }
  if (o.json) {
    std::cout << roof.dump(1) << "\n";
  } else {
    std::cout << fmt::format("{}: {}\n", cloud_file.string(), f.reason);
    if (f.fit.status == jishou::RoofFitStatus::found)
      std::cout << fmt::format("roof points to the model: RMS {:.4f} m ({:.0f} % inliers), fit {:.2f} s, components {:.2f} s\n",
                               f.fit.rms_m, 100 * f.fit.inlier_fraction, f.seconds_fit, f.seconds_components);
  }
  if (f.status != jishou::RoofFindingStatus::found) {
    jishou::log_error("{}: {}", cloud_file.string(), f.reason);
    exit_code = int(jishou::ExitCode::data);
  }
}

void setup(CLI::App& app, int& exit_code) {
  auto opts = std::make_shared<RoofOptions>();
  auto* cmd = app.add_subcommand("roof", "Fit the roof model to a survey cloud and find its decorative components by the slot rules");
  cmd->add_option("INPUT", opts->input, "A building folder (building.toml names the cloud) or a cloud file")->required();
  cmd->add_option("--roof-type", opts->roof_type, "Use this roof type (DH DG DP SH SA SP SO SG SF); default: chosen by the fit");
  cmd->add_option("--out", opts->out, "Write OUT/roof.json and OUT/cloud_detections.json");
  cmd->add_option("--library", opts->library, "Template library folder (default: the starter library)");
  cmd->add_flag("--json", opts->json, "Print roof.json on stdout");
  cmd->footer(jishou::cli::example("jishou roof t --out r --json   (after: jishou synth --preset taihemen --out t)"));
  cmd->callback([opts, &exit_code] { run_roof(*opts, exit_code); });
}

}  // namespace
JISHOU_REGISTER_COMMAND(150, setup);
