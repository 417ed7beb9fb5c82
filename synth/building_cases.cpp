#include "synth/building_cases.hpp"

#include <fmt/format.h>

#include "synth/case_generator.hpp"
#include "engine/cloud_io.hpp"
#include "library/mesh_io.hpp"
#include "synth/truth.hpp"
#include "library/error.hpp"

namespace jishou {

BuildingCasesReport write_building_cases(const Library& lib, const BuildingCaseInputs& b,
                                         const std::filesystem::path& out, const CropSettings& crop) {
  const std::vector<TruthComponent> truth = read_truth(b.truth);
  const std::vector<Detection> detections = read_detections(b.detections);
  const Cloud cloud = read_cloud(b.cloud);
  BuildingCasesReport report;
  for (const Detection& d : detections) {
    const Cloud scan = crop_region(cloud, d.region, crop);
    const auto [lo, hi] = d.region.bounds(0);
    const Eigen::Vector3d centre = 0.5 * (lo + hi);
    const TruthComponent* match = nullptr;
    for (const TruthComponent& t : truth) {
      const bool same_type = d.code.empty() ? t.cls == d.label : t.code == d.code;
      const Eigen::Vector3d p = t.T.topRightCorner<3, 1>();
      const auto [clo, chi] = d.region.bounds(crop.margin_fraction * (hi - lo).maxCoeff() + crop.margin_m);
      if (!same_type || !((p.array() >= clo.array()).all() && (p.array() <= chi.array()).all())) continue;
      if (!match || (p - centre).norm() < (match->T.topRightCorner<3, 1>() - centre).norm()) match = &t;
    }
    const Entry* e = match ? lib.find(match->code) : nullptr;
    if (!e || scan.size() < 30) {
      ++report.skipped;
      continue;
    }
    BenchCase c;
    c.name = fmt::format("{}_{}_{}", b.id, d.id, e->code);
    c.templ = load_mesh(lib, *e);
    const double k = nominal_scale(*e, c.templ);
    // Template at its nominal size about its origin (FORMAT.md); the truth absorbs 1/k.
    for (auto& v : c.templ.vertices) v = ((c.templ.origin + v.cast<double>()) * k).cast<float>();
    c.templ.origin.setZero();
    c.scan = scan;
    c.tolerance_m = lod_tolerance_m(e->lod);
    Eigen::Matrix4d T = match->T;
    T.topLeftCorner<3, 3>() /= k;
    c.truth = T;
    c.region = d.region.bounds(0);
    CaseSpec spec;
    spec.name = c.name;
    spec.size_m = e->nominal_size_m;
    spec.clutter = true;
    spec.offset = scan.origin.norm() > 1e5;
    spec.tolerance_m = c.tolerance_m;
    write_bench_case(c, spec, out / c.name);
    ++report.cases;
  }
  return report;
}

}  // namespace jishou
