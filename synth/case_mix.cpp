#include "synth/case_mix.hpp"

#include <fmt/format.h>


#include "synth/procedural_shapes.hpp"

namespace jishou {

namespace {

// One scenario of the mix: the case's spec (points, noise, what the survey adds or takes away);
// the near-symmetric one fits a shape made for the case instead of a drawn template.
struct Scenario {
  const char* tag;
  CaseSpec spec;
  bool near_symmetric = false;
};

// The first eight are bench-gen's original mix (same cases for a seed); the rest add what other
// generators found: sparse clutter, strong anisotropy, dense crops, one-sided scans, symmetry.
// Unnamed fields keep CaseSpec's defaults (10,000 points, 3 mm noise).
const std::vector<Scenario>& mix() {
  static const std::vector<Scenario> m = {
      {"clean", {}},
      {"clutter", {.clutter = true}},
      {"clutter-partial", {.clutter = true, .partial = true}},
      {"noise8", {.noise_sigma_m = 0.008}},
      {"sparse1k", {.points = 1000}},
      {"outliers", {.outlier_ratio = 0.03, .clutter = true}},
      {"aniso", {.anisotropic = true}},
      {"offset-aniso", {.clutter = true, .anisotropic = true, .offset = true}},
      {"sparse-clutter", {.points = 1500, .clutter = true}},
      {"aniso-strong", {.clutter = true, .anisotropic = true, .aniso_min_spread = 0.14}},
      {"dense50k", {.points = 50000, .clutter = true}},
      {"one-sided", {.clutter = true, .one_sided = true}},
      {"near-symmetric", {.clutter = true}, true},
  };
  return m;
}

constexpr std::uint64_t kShapeStream = 0x5E7;       // the near-symmetric shape's own random stream
constexpr double kNearSymmetricSizeM[2] = {0.3, 0.6};  // its largest extent (m)
constexpr double kAsymmetry[2] = {0.05, 0.15};         // its larger knob's extra radius (share)

}  // namespace

std::vector<CaseSource> library_sources(const Library& lib) {
  std::vector<CaseSource> out;
  for (const Entry& e : lib.entries) out.push_back({e.code, load_mesh(lib, e), e.nominal_size_m});
  return out;
}

const std::vector<std::string>& scenario_tags() {
  static const std::vector<std::string> tags = [] {
    std::vector<std::string> t;
    for (const Scenario& s : mix()) t.emplace_back(s.tag);
    return t;
  }();
  return tags;
}

CaseMix::CaseMix(const std::vector<CaseSource>& sources, std::uint64_t seed)
    : sources_(sources), seed_(seed), rng_(seed, 0x6E4) {
  if (sources_.empty()) throw UsageError("case mix: no template to draw");
}

MixedCase CaseMix::next() {
  const int i = index_++;
  const CaseSource& src = sources_[rng_.below(sources_.size())];
  const Scenario& sc = mix()[std::size_t(i) % mix().size()];
  MixedCase m;
  m.scenario = sc.tag;
  CaseSpec& spec = m.spec;
  spec = sc.spec;
  spec.seed = seed_ * 1000 + std::uint64_t(i);
  if (sc.near_symmetric) {
    CounterRng shape_rng(spec.seed, kShapeStream);
    const double a = kAsymmetry[0] + (kAsymmetry[1] - kAsymmetry[0]) * shape_rng.uniform();
    m.mesh = near_symmetric_shape(a, shape_rng);
    spec.size_m = kNearSymmetricSizeM[0] + (kNearSymmetricSizeM[1] - kNearSymmetricSizeM[0]) * shape_rng.uniform();
    spec.name = fmt::format("gen{:02d}_nearsym_{}", i + 1, sc.tag);
  } else {
    m.mesh = src.mesh;
    spec.size_m = src.size_m;
    spec.name = fmt::format("gen{:02d}_{}_{}", i + 1, src.name, sc.tag);
  }
  return m;
}

Mesh near_symmetric_shape(double asymmetry, CounterRng& rng) {
  using shapes::V3;
  const double len = 0.45 + 0.1 * rng.uniform(), wid = 0.18 + 0.06 * rng.uniform(), hgt = 0.18 + 0.06 * rng.uniform();
  shapes::Superquadric body;
  body.radii = V3(len, wid, hgt);
  body.e_lat = 0.6 + 0.3 * rng.uniform();
  body.e_lon = 0.7 + 0.3 * rng.uniform();
  shapes::Part p = shapes::superquadric(body).translate(V3(0, 0, hgt));
  const double knob = 0.1 + 0.04 * rng.uniform();
  const V3 at(0.85 * len, 0, 2 * hgt);
  p.append(shapes::ellipsoid(at, V3::Constant(knob)));
  p.append(shapes::ellipsoid(V3(-at.x(), 0, at.z()), V3::Constant(knob * (1 + asymmetry))));
  return shapes::to_mesh(p);
}

}  // namespace jishou
