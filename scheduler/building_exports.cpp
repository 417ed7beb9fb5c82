#include "scheduler/building_exports.hpp"

#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/parallel_invoke.h>

#include <array>

#include "library/log.hpp"
#include "roof/roof_mesh.hpp"
#include "scheduler/component_views.hpp"
#include "scheduler/export_cityjson.hpp"
#include "scheduler/export_gltf.hpp"
#include "scheduler/export_ifc.hpp"
#include "scheduler/export_report.hpp"
#include "scheduler/image_draw.hpp"

namespace jishou {
namespace fs = std::filesystem;

namespace {

// The building as the exporters see it; `body` holds the roof body mesh it points to.
ExportBuilding export_building(const ExportInputs& in, Mesh& body) {
  const BuildingPlan& p = in.plan;
  ExportBuilding b;
  b.id = p.input.id;
  b.name = p.input.name;
  b.roof_type = p.input.roof_type;
  b.grade = p.input.grade;
  b.crs = p.input.crs;
  b.offset = in.offset;
  b.components = in.components;
  b.lib = &in.lib;
  b.mesh = in.mesh;
  if (in.placements.contains("accuracy")) b.truth = in.placements["accuracy"];
  if (p.roof_model) {
    body = roof_body_mesh(*p.roof_model, in.offset);
    b.roof_body = &body;
    b.roof_form = std::string(to_string(p.roof_model->form));
    for (const RidgeLine& r : ridge_lines(*p.roof_model)) {
      ExportRidge e{std::string(to_string(r.kind)), {}};
      for (const auto& q : r.points) e.points.push_back(p.roof_model->to_survey(q));
      b.ridges.push_back(std::move(e));
    }
  }
  return b;
}

// The report's pictures: each fitted component from the front and the top, in parallel, as PNG.
void add_component_views(const ExportInputs& in, const FittedScene& scene, BuildingFiles& f) {
  if (!in.cloud) return;
  std::vector<std::size_t> fitted;
  for (std::size_t i = 0; i < in.components.size(); ++i)
    if (in.components[i].has_pose) fitted.push_back(i);
  const ComponentViewSettings vs;
  const CloudColumns columns(*in.cloud);
  std::vector<std::array<std::string, 2>> png(fitted.size());
  tbb::parallel_for(std::size_t(0), fitted.size(), [&](std::size_t k) {
    const ComponentOutcome& c = in.components[fitted[k]];
    const ComponentViews v = render_component_views(*in.cloud, c, in.mesh(c.code), scene, vs, &columns);
    if (v.front.empty()) return;
    png[k] = {png_bytes(v.front, vs.size_px, vs.size_px), png_bytes(v.top, vs.size_px, vs.size_px)};
  });
  for (std::size_t k = 0; k < fitted.size(); ++k) {
    if (png[k][0].empty()) continue;
    const std::string stem = std::string(kReportViewsDir) + "/" + in.components[fitted[k]].detection;
    f.push_back({stem + "_front.png", std::move(png[k][0])});
    f.push_back({stem + "_top.png", std::move(png[k][1])});
  }
}

}  // namespace

BuildingFiles make_building_files(const ExportInputs& in, const ExportSettings& s, std::vector<std::string> outputs) {
  Mesh body;
  const ExportBuilding b = export_building(in, body);
  for (std::size_t i : missing_pose(b))
    log_warn("{}: component {} is placed but has no pose: left out of roof.glb, roof.ifc and roof.city.json", b.id,
             b.components[i].detection);
  GltfSettings gs;
  if (s.glb_scan) gs.scan = in.cloud, gs.scan_max_points = s.glb_scan_points;
  // The deliverables are independent of each other: made side by side (the viewer embeds the GLB).
  std::string glb, ifc, city, csv, viewer;
  BuildingFiles views;
  tbb::parallel_invoke(
      [&] {  // the longest chain first: the fitted scene, then the report's views beside the caller's use
        if (!in.cloud || (!s.report && !in.with_scene)) return;
        const FittedScene scene(in.components, in.mesh);
        tbb::parallel_invoke([&] { if (s.report) add_component_views(in, scene, views); },
                             [&] { if (in.with_scene) in.with_scene(scene); });
      },
      [&] {
        glb = roof_glb(b, gs);
        if (s.viewer && s.viewer_assets) viewer = viewer_html(*s.viewer_assets, glb, b.name);
      },
      [&] {
        if (s.ifc) ifc = ifc_text(b, IfcSettings{s.ifc_baked});
      },
      [&] {
        if (s.cityjson) city = cityjson_building_text(b) + "\n";
        if (s.csv) csv = placements_csv(b);
      });
  BuildingFiles f;
  for (auto& [name, bytes] : std::initializer_list<std::pair<const char*, std::string*>>{
           {"roof.glb", &glb}, {"roof.ifc", &ifc}, {"roof.city.json", &city}, {"placements.csv", &csv}, {"viewer.html", &viewer}})
    if (!bytes->empty()) {
      outputs.push_back(name);
      f.push_back({name, std::move(*bytes)});
    }
  if (s.report) {
    const ReportFiles rf{outputs, views.empty() ? "" : kReportViewsDir};
    f.push_back({"report.html", building_report_html(b, in.placements, rf)});
    for (auto& v : views) f.push_back(std::move(v));
  }
  return f;
}

}  // namespace jishou
