// `jishou mesh info FILE`: format, vertices, triangles and the triangles the reader dropped
// (degenerate, non-finite, bad index) of a template mesh file, with its bounding box and area.
#include <fmt/format.h>

#include <iostream>
#include <nlohmann/json.hpp>

#include "library/mesh_io.hpp"
#include "tools/command_registry.hpp"

namespace {

struct InfoOptions {
  std::string file;
  bool json = false;
};

void run_info(const InfoOptions& o) {
  jishou::MeshFileInfo info;
  const jishou::Mesh mesh = jishou::read_mesh(o.file, &info);
  const auto [llo, lhi] = mesh.local_bounds();
  const Eigen::Vector3d lo = mesh.origin + llo.cast<double>(), hi = mesh.origin + lhi.cast<double>();
  if (o.json) {
    nlohmann::json j;
    j["file"] = o.file;
    j["format"] = info.format;
    j["vertices"] = mesh.vertices.size();
    j["triangles"] = mesh.faces.size();
    j["triangles_read"] = info.triangles_read;
    j["dropped"] = {{"degenerate", info.dropped_degenerate},
                    {"nonfinite", info.dropped_nonfinite},
                    {"bad_index", info.dropped_bad_index}};
    j["bbox"] = {{"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}};
    j["origin"] = {mesh.origin.x(), mesh.origin.y(), mesh.origin.z()};
    j["area"] = mesh.area();
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << fmt::format("file        {}\nformat      {}\nvertices    {}\ntriangles   {} of {} read\n", o.file,
                           info.format, mesh.vertices.size(), mesh.faces.size(), info.triangles_read);
  std::cout << fmt::format("dropped     {} degenerate, {} non-finite, {} bad index\n", info.dropped_degenerate,
                           info.dropped_nonfinite, info.dropped_bad_index);
  std::cout << fmt::format("bbox min    {:.6f} {:.6f} {:.6f}\nbbox max    {:.6f} {:.6f} {:.6f}\n", lo.x(), lo.y(),
                           lo.z(), hi.x(), hi.y(), hi.z());
  std::cout << fmt::format("area        {:.6g}\n", mesh.area());
}

void setup(CLI::App& app, int&) {
  auto* mesh = app.add_subcommand("mesh", "Inspect template mesh files (OBJ, PLY, STL, OFF, glTF/GLB)");
  mesh->require_subcommand(1);
  mesh->footer(jishou::cli::example("jishou mesh info lion.obj --json"));
  auto opts = std::make_shared<InfoOptions>();
  auto* info = mesh->add_subcommand(
      "info", "Print format, vertex and triangle counts, dropped triangles (degenerate, non-finite, bad index), bbox");
  info->add_option("FILE", opts->file, "Mesh file: .obj .ply .stl .off .gltf .glb")->required();
  info->add_flag("--json", opts->json, "Print one JSON object on stdout");
  info->footer(jishou::cli::example("jishou mesh info ../shared/data/cgal-scanned-figurines/lion-head.off"));
  info->callback([opts] { run_info(*opts); });
}

}  // namespace
JISHOU_REGISTER_COMMAND(250, setup);
