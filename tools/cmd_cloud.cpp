// `jishou cloud info FILE`: format, point count, bounding box (full survey coordinates),
// properties and dropped non-finite points of a cloud file.
#include <fmt/format.h>

#include <iostream>
#include <nlohmann/json.hpp>

#include "engine/cloud_io.hpp"
#include "library/error.hpp"
#include "library/log.hpp"
#include "tools/command_registry.hpp"

namespace {

struct InfoOptions {
  std::string file;
  bool json = false;
};

// Exit 65 when the file holds no usable point (the bounding box is then none, never zeros).
void run_info(const InfoOptions& o, int& exit_code) {
  jishou::CloudFileInfo info;
  const jishou::Cloud cloud = jishou::read_cloud(o.file, &info);
  const Eigen::Vector3d lo = info.bbox_min, hi = info.bbox_max;  // exact double bounds, not float-rounded
  const bool none = info.points == 0;
  if (none) {
    jishou::log_error("{}: no usable point ({} non-finite dropped)", o.file, info.dropped_nonfinite);
    exit_code = int(jishou::ExitCode::data);
  }
  if (o.json) {
    nlohmann::json j;
    j["file"] = o.file;
    j["format"] = info.format;
    j["points"] = info.points;
    j["dropped_nonfinite"] = info.dropped_nonfinite;
    j["properties"] = info.properties;
    j["coord_type"] = info.coord_type;
    j["has_normals"] = !cloud.normals.empty();
    j["bbox"] = none ? nlohmann::json(nullptr) : nlohmann::json{{"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}};
    j["origin"] = {cloud.origin.x(), cloud.origin.y(), cloud.origin.z()};
    std::cout << j.dump(2) << "\n";
    return;
  }
  // Six decimals: sub-millimetre at survey coordinates such as 4 400 000 m.
  std::cout << fmt::format("file        {}\nformat      {}\npoints      {}\ndropped     {} non-finite\n", o.file,
                           info.format, info.points, info.dropped_nonfinite);
  std::cout << fmt::format("coordinates {}\nproperties  {}\nnormals     {}\n", info.coord_type,
                           fmt::join(info.properties, " "), cloud.normals.empty() ? "no" : "yes");
  if (none) {
    std::cout << "bbox        none (no usable point)\n";
    return;
  }
  std::cout << fmt::format("bbox min    {:.6f} {:.6f} {:.6f}\nbbox max    {:.6f} {:.6f} {:.6f}\n", lo.x(), lo.y(),
                           lo.z(), hi.x(), hi.y(), hi.z());
  std::cout << fmt::format("size        {:.6f} {:.6f} {:.6f}\n", hi.x() - lo.x(), hi.y() - lo.y(), hi.z() - lo.z());
}

void setup(CLI::App& app, int& exit_code) {
  auto* cloud = app.add_subcommand("cloud", "Inspect survey point-cloud files (PLY, PCD, XYZ/PTS, LAS)");
  cloud->require_subcommand(1);
  cloud->footer(jishou::cli::example("jishou cloud info scan.ply --json"));
  auto opts = std::make_shared<InfoOptions>();
  auto* info = cloud->add_subcommand(
      "info", "Print format, point count, bounding box (full survey coordinates), properties and dropped points");
  info->add_option("FILE", opts->file, "Cloud file: .ply .pcd .xyz .txt .pts .las")->required();
  info->add_flag("--json", opts->json, "Print one JSON object on stdout");
  info->footer(jishou::cli::example("jishou cloud info ../shared/data/las-samples/simple.las --json"));
  info->callback([opts, &exit_code] { run_info(*opts, exit_code); });
}

}  // namespace
JISHOU_REGISTER_COMMAND(200, setup);
