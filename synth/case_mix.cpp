#include "synth/case_mix.hpp"

#include <fmt/format.h>

#include <iterator>

#include "synth/procedural_shapes.hpp"

namespace jishou {

namespace {

// One scenario of the mix: the scan's size and what the survey adds or takes away.
struct Scenario {
  const char* tag;
  std::size_t points;
  double noise, outliers;
  bool clutter, partial, aniso, offset;
  double aniso_min_spread = 0;  // per-axis scale spread the case must reach (0: any)
  bool one_sided = false;       // one or two scanner stations on one side (a range scan)
  bool near_symmetric = false;  // a shape made for the case, nearly its own half turn
};

// The first eight are bench-gen's original mix (same cases for a seed); the rest add what other
// generators found: sparse clutter, strong anisotropy, dense crops, one-sided scans, symmetry.
constexpr Scenario kMix[] = {
    {"clean", 10000, 0.003, 0.0, false, false, false, false},
    {"clutter", 10000, 0.003, 0.0, true, false, false, false},
    {"clutter-partial", 10000, 0.003, 0.0, true, true, false, false},
    {"noise8", 10000, 0.008, 0.0, false, false, false, false},
    {"sparse1k", 1000, 0.003, 0.0, false, false, false, false},
    {"outliers", 10000, 0.003, 0.03, true, false, false, false},
    {"aniso", 10000, 0.003, 0.0, false, false, true, false},
    {"offset-aniso", 10000, 0.003, 0.0, true, false, true, true},
    {"sparse-clutter", 1500, 0.003, 0.0, true, false, false, false},
    {"aniso-strong", 10000, 0.003, 0.0, true, false, true, false, 0.14},
    {"dense50k", 50000, 0.003, 0.0, true, false, false, false},
    {"one-sided", 10000, 0.003, 0.0, true, false, false, false, 0, true},
    {"near-symmetric", 10000, 0.003, 0.0, true, false, false, false, 0, false, true},
};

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
    for (const Scenario& s : kMix) t.emplace_back(s.tag);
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
  const Scenario& sc = kMix[std::size_t(i) % std::size(kMix)];
  MixedCase m;
  m.scenario = sc.tag;
  CaseSpec& spec = m.spec;
  spec.seed = seed_ * 1000 + std::uint64_t(i);
  spec.points = sc.points;
  spec.noise_sigma_m = sc.noise;
  spec.outlier_ratio = sc.outliers;
  spec.clutter = sc.clutter;
  spec.partial = sc.partial;
  spec.anisotropic = sc.aniso;
  spec.offset = sc.offset;
  spec.aniso_min_spread = sc.aniso_min_spread;
  spec.one_sided = sc.one_sided;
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
