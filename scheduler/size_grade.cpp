#include "scheduler/size_grade.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "library/median.hpp"

namespace jishou {

namespace {
double size_of(const Eigen::Vector3d& scale, const std::string& code, const ScalePrior& prior) {
  const double p = prior(code);
  return scale.mean() / (p > 0 ? p : 1.0);
}
bool large_kind(const Entry& e) {
  return e.category == Category::wen_shou || e.category == Category::chui_shou || e.category == Category::tao_shou;
}
bool beyond(double x, double grade, double band) { return x > grade * (1 + band) || x < grade / (1 + band); }
// Off the grade: the mean size, or the size along one axis.
bool off_grade(const ComponentOutcome& c, double grade, const ScalePrior& prior, const SizeGradeSettings& s) {
  if (beyond(size_of(c.scale, c.code, prior), grade, s.band)) return true;
  for (int k = 0; k < 3; ++k)
    if (beyond(size_of(Eigen::Vector3d::Constant(c.scale(k)), c.code, prior), grade, s.axis_band)) return true;
  return false;
}
// The rotation between two poses (their linear parts with the scales divided out), degrees.
double turn_deg(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  Eigen::Matrix3d ra = a.topLeftCorner<3, 3>(), rb = b.topLeftCorner<3, 3>();
  for (int k = 0; k < 3; ++k) {
    ra.col(k).normalize();
    rb.col(k).normalize();
  }
  const double c = std::clamp(((ra.transpose() * rb).trace() - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180 / M_PI;
}
}  // namespace

SizeGrade estimate_size_grade(const std::vector<ComponentOutcome>& comps, const Library& lib, const ScalePrior& prior,
                              const SizeGradeSettings& s) {
  SizeGrade g;
  if (!s.enabled) return g;
  std::vector<double> sizes;
  for (const ComponentOutcome& c : comps) {
    const bool refitted = c.refit_grade > 0;
    const ComponentStatus status = refitted ? c.first_status : c.status;
    const bool placed = status == ComponentStatus::placed ||
                        (!refitted && c.status == ComponentStatus::rejected && c.has_pose && c.reason.rfind("building consistency: ", 0) == 0);
    const Entry* e = lib.find(c.code);
    if (!placed || !c.has_pose || !e || !large_kind(*e)) continue;
    sizes.push_back(size_of(refitted ? c.first_scale : c.scale, c.code, prior));
  }
  g.members = int(sizes.size());
  if (g.members >= s.min_members) g.grade = median(sizes);
  return g;
}

std::vector<std::size_t> refit_candidates(const std::vector<ComponentOutcome>& comps, const SizeGrade& g,
                                          const ScalePrior& prior, const SizeGradeSettings& s) {
  std::vector<std::size_t> out;
  if (!s.enabled || !(g.grade > 0)) return out;
  for (std::size_t i = 0; i < comps.size(); ++i) {
    const ComponentOutcome& c = comps[i];
    if (c.refit_grade > 0 || c.tried.empty()) continue;  // refitted already, or never registered
    const bool placed = c.status == ComponentStatus::placed ||
                        (c.status == ComponentStatus::rejected && c.reason.rfind("building consistency: ", 0) == 0);
    if (!placed || (c.has_pose && off_grade(c, g.grade, prior, s))) out.push_back(i);
  }
  return out;
}

ComponentOutcome merge_refit(const ComponentOutcome& first, const ComponentOutcome& refit, const SizeGrade& g,
                             const ScalePrior& prior, const SizeGradeSettings& s) {
  const std::string at = fmt::format("at the building's size grade {:.3f} (median of {} large components)", g.grade, g.members);
  ComponentOutcome out = refit.status == ComponentStatus::placed ? refit : first;
  out.refit_grade = g.grade;
  out.first_status = first.status;
  out.first_scale = first.scale;
  const double turn = first.has_pose && refit.has_pose ? turn_deg(first.T, refit.T) : 0.0;
  if (refit.status == ComponentStatus::placed && first.status == ComponentStatus::placed && turn > s.max_turn_deg) {
    out.status = ComponentStatus::rejected;
    out.lod = 0;
    out.reason = fmt::format("ambiguous pose: refitted {} it turns {:.0f}° from its first fit (at most {:.0f}°): {}", at, turn,
                             s.max_turn_deg, refit.reason);
  } else if (refit.status == ComponentStatus::placed) {
    out.reason = fmt::format("refitted {}: {}", at, refit.reason);
  } else if (first.status == ComponentStatus::placed) {
    out.status = ComponentStatus::rejected;
    out.lod = 0;
    out.reason = fmt::format("its size is {:.2f}× the building's size grade; refitted {}: {}",
                             size_of(first.scale, first.code, prior) / g.grade, at, refit.reason);
  } else {
    out.reason = fmt::format("{}; refitted {}: {}", first.reason, at, refit.reason);
  }
  return out;
}

}  // namespace jishou
