// The scenario mix of generated registration cases: what `jishou bench-gen` writes and what the
// judge set of perf/registration_bench runs. Case i of a seed takes scenario i mod the mix's size
// and a template drawn from the sources (or, for the near-symmetric scenario, a shape made for it).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "library/catalogue.hpp"
#include "library/mesh.hpp"
#include "library/random.hpp"
#include "synth/case_generator.hpp"

namespace jishou {

// A template the mix may draw: its mesh (z up) and the size the case gives it (m).
struct CaseSource {
  std::string name;
  Mesh mesh;
  double size_m = 0.3;
};

// Every entry of a library as sources (meshes loaded, nominal sizes).
std::vector<CaseSource> library_sources(const Library& lib);

struct MixedCase {
  std::string scenario;  // the mix's tag (clean, clutter, …, near-symmetric)
  CaseSpec spec;
  Mesh mesh;             // the template before generate_case normalises it
};

// The mix's scenario tags, in the order cases take them.
const std::vector<std::string>& scenario_tags();

// Draws the cases of one seed in order; deterministic for (sources, seed).
class CaseMix {
 public:
  CaseMix(const std::vector<CaseSource>& sources, std::uint64_t seed);
  MixedCase next();

 private:
  const std::vector<CaseSource>& sources_;
  std::uint64_t seed_;
  CounterRng rng_;
  int index_ = 0;
};

// A shape a half turn about its up axis nearly maps onto itself: an elongated body with an end knob
// on each side, one of them larger by `asymmetry` (0.05–0.15: a few % of its surface mismatches).
Mesh near_symmetric_shape(double asymmetry, CounterRng& rng);

}  // namespace jishou
