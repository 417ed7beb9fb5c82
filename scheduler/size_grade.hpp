// One size grade (样) per building: its glazed components are made to one scale, so the building
// tells a small, sparsely surveyed beast how big it must be. After every component of a building is
// registered, the grade is estimated from the first fits of its large components (wen shou, chui
// shou, tao shou — the ones the scan supports best), and each component whose fit is rejected or
// sized off the grade is fitted again with its scale held to the grade. A refit placed replaces the
// first fit; a first fit off the grade whose refit fails becomes rejected, with both reasons.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "detection/outcome.hpp"
#include "library/catalogue.hpp"

namespace jishou {

struct SizeGradeSettings {
  bool enabled = true;
  int min_members = 3;        // placed large components the grade needs (else no refit at all)
  double band = 0.06;         // a placed fit sized beyond ×/÷ (1 + band) of the grade is refitted …
  double axis_band = 0.08;    // … or one whose scale along any axis is beyond ×/÷ (1 + axis_band) of it
  double refit_band = 0.08;   // the refit's scale bounds about the grade (×/÷ 1 ± this)
  double max_turn_deg = 25;   // a refit turned further than this from a placed first fit: the pose is ambiguous
};

struct SizeGrade {
  double grade = 0;   // median of size / nominal size over the members; 0 when too few
  int members = 0;
};

// The size of a fit: its mean per-axis scale over the template's nominal scale.
using ScalePrior = std::function<double(const std::string& code)>;

// The grade from the first fits (a refitted row counts by its first fit) of placed wen shou,
// chui shou and tao shou.
SizeGrade estimate_size_grade(const std::vector<ComponentOutcome>& comps, const Library& lib, const ScalePrior& prior,
                              const SizeGradeSettings& settings = {});

// The rows to refit at the grade: first fits (never refitted) that were rejected after a
// registration, or placed off the grade.
std::vector<std::size_t> refit_candidates(const std::vector<ComponentOutcome>& comps, const SizeGrade& g,
                                          const ScalePrior& prior, const SizeGradeSettings& settings = {});

// The row after its refit: the refit if placed, else the first fit — rejected when it was placed
// off the grade — with the refit's reason appended. A placed refit turned from a placed first fit
// by more than max_turn_deg (a beast seen front for back) is rejected as ambiguous. Both carry the
// refit record.
ComponentOutcome merge_refit(const ComponentOutcome& first, const ComponentOutcome& refit, const SizeGrade& g,
                             const ScalePrior& prior, const SizeGradeSettings& settings = {});

}  // namespace jishou
