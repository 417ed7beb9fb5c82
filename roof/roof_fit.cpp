// The roof fit: top surface grid, footprint, the Huber-weighted LM fit per form, model selection.
#include "roof/roof_fit.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <optional>

#include <tbb/parallel_for.h>

#include <fmt/format.h>
#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>

#include "library/log.hpp"
#include "library/median.hpp"
#include "roof/footprint.hpp"
#include "roof/top_surface.hpp"

namespace jishou {

std::string_view to_string(RoofFitStatus s) { return s == RoofFitStatus::found ? "found" : "no_roof"; }

namespace {

constexpr double kHalfLnN = 0.5;          // BIC weight of one parameter: ½ ln(points)
constexpr int kIrlsRounds = 4;            // reweighting rounds of the surface fit
constexpr double kCauchyScale = 2.0;      // Cauchy weights' scale, in Huber thresholds
constexpr double kHangBandM = 0.3;        // skirt points this near the upper eave may be what hangs from it (m)
constexpr int kMaxEvaluations = 300;      // LM function evaluations per round
constexpr double kMinRise = 0.3, kMaxRise = 40.0;
constexpr double kMinConcavity = -0.5, kMaxConcavity = 0.95;
constexpr double kMinEndRun = 0.3;        // end faces' run, fraction of the half depth
constexpr double kMinGableRun = 0.05;     // gable-and-hip skirt run, fraction of the half depth
// and at most this share of the end faces' run: a skirt rising most of the roof's height is a hip
// roof (or, with a main ridge under a metre long, a pyramid) and is left to those forms.
constexpr double kMaxGableRunShare = 0.7;
constexpr double kMaxUpturnM = 0.8;       // corner upturn: a few tenths of a metre on real roofs
constexpr double kTruncateM = 0.15;        // model selection and crease search: residuals count at most this much (m)
constexpr std::size_t kRunGridSteps = 40;  // grid of the crease runs (end faces, gable foot)
constexpr double kPlateauShare = 0.002;    // grid costs within this share of the lowest are one plateau

constexpr double kMaxYawRefine = 0.05;     // the slopes turn the footprint's frame by at most this (rad, ~3°)
constexpr double kMaxShiftRefine = 0.5;    // and shift it by at most this (m)
// A refined frame moving the roof's ends by less than this is kept as it was (its refit would
// change the slopes by under a third of the surface-fit threshold) (m).
constexpr double kFrameMovedM = 0.01;

// Gable walls (SO or SF): see gable_subtype.
constexpr double kWallSearchM = 2.0, kWallOutsideM = 0.2, kWallMiddleShare = 0.6, kUnderRoofM = 0.6;
constexpr std::size_t kMinWallPoints = 20;
constexpr double kWallBinM = 0.05;      // bins of the wall points' distance from the middle (m)
constexpr double kWallEndShare = 0.1;   // an end's wall face holds this share of the other end's points
constexpr double kWallMinWidthM = 1.0, kWallMinHeightM = 0.5;  // a wall's face reaches this far across and up (m)

// Round ridge (SG): see main_ridge_stand.
constexpr double kRidgeHalfWidthM = 0.3, kRidgeMiddleShare = 0.6, kRidgeStretchM = 0.2;
constexpr std::size_t kMinRidgeStretches = 10;
constexpr double kRoundRidgeMaxStandM = 0.05;  // a main ridge standing lower over the crest is none: the slopes roll over (m)

enum class Param { eave_z, rise, concavity, upturn, end_run, gable_run, lower_eave_z, lower_slope, lower_curve, yaw, shift_u, shift_v };

// One candidate: the form, the parameters it frees, and the model they write into; `pose`
// (yaw rad, shift u and v m) moves the sample into the model's frame: p ↦ R(−yaw)(p − shift).
struct Candidate {
  RoofModel model;
  std::vector<Param> params;
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();
};

// The candidate's roof height under a sample point (NaN off the roof).
double height_at(const Candidate& c, const Eigen::Vector3d& p) {
  if (c.pose.isZero()) return c.model.height(p.x(), p.y());
  const double cs = std::cos(c.pose.x()), sn = std::sin(c.pose.x());
  const double u = p.x() - c.pose.y(), v = p.y() - c.pose.z();
  return c.model.height(cs * u + sn * v, -sn * u + cs * v);
}

double get(const Candidate& c, Param p) {
  const RoofModel& m = c.model;
  switch (p) {
    case Param::yaw: return c.pose.x();
    case Param::shift_u: return c.pose.y();
    case Param::shift_v: return c.pose.z();
    case Param::eave_z: return m.eave_z;
    case Param::rise: return m.rise;
    case Param::concavity: return m.concavity;
    case Param::upturn: return m.upturn;
    case Param::end_run: return m.end_run;
    case Param::gable_run: return m.gable_run;
    case Param::lower_eave_z: return m.lower_eave_z;
    case Param::lower_slope: return m.lower_slope;
    case Param::lower_curve: return m.lower_curve;
  }
  return 0;
}

// Writes x into the candidate, clamped to the parameters' physical ranges.
void put(Candidate& c, Param p, double x) {
  RoofModel& m = c.model;
  const double Y = m.half_depth, X = m.half_length;
  switch (p) {
    case Param::yaw: c.pose.x() = std::clamp(x, -kMaxYawRefine, kMaxYawRefine); break;
    case Param::shift_u: c.pose.y() = std::clamp(x, -kMaxShiftRefine, kMaxShiftRefine); break;
    case Param::shift_v: c.pose.z() = std::clamp(x, -kMaxShiftRefine, kMaxShiftRefine); break;
    case Param::eave_z: m.eave_z = x; break;
    case Param::rise: m.rise = std::clamp(x, kMinRise, kMaxRise); break;
    case Param::concavity: m.concavity = std::clamp(x, kMinConcavity, kMaxConcavity); break;
    case Param::upturn: m.upturn = std::clamp(x, 0.0, kMaxUpturnM); break;
    case Param::end_run: m.end_run = std::clamp(x, kMinEndRun * Y, std::max(kMinEndRun * Y, X)); break;
    case Param::gable_run: m.gable_run = std::clamp(x, kMinGableRun * Y, std::max(kMinGableRun * Y, kMaxGableRunShare * std::min(m.end_run, X))); break;
    case Param::lower_eave_z: m.lower_eave_z = x; break;
    case Param::lower_slope: m.lower_slope = std::clamp(x, 0.0, 3.0); break;
    case Param::lower_curve: m.lower_curve = std::clamp(x, -1.0, 1.0); break;
  }
}

struct SurfaceFunctor {
  using Scalar = double;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
  const std::vector<Eigen::Vector3d>* uvz;
  const std::vector<double>* weight;
  Candidate* cand;
  int inputs() const { return int(cand->params.size()); }
  int values() const { return int(uvz->size()); }
  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& f) const {
    Candidate c = *cand;
    for (std::size_t k = 0; k < cand->params.size(); ++k) put(c, cand->params[k], x(Eigen::Index(k)));
    for (std::size_t i = 0; i < uvz->size(); ++i) {
      const Eigen::Vector3d& p = (*uvz)[i];
      const double h = height_at(c, p);
      f(Eigen::Index(i)) = (*weight)[i] * (std::isfinite(h) ? p.z() - h : 0.0);
    }
    return 0;
  }
};

double huber_cost(double r, double k) {
  const double a = std::abs(r) / k;
  return a <= 1 ? 0.5 * a * a : a - 0.5;
}

// Huber-IRLS Levenberg–Marquardt over the candidate's free parameters on the frame sample.
void fit_surface(Candidate& c, const std::vector<Eigen::Vector3d>& uvz, double huber) {
  std::vector<double> w(uvz.size(), 1.0);
  // Huber weights from the start model, then Cauchy weights: components standing metres off
  // the slopes must not pull them (Huber keeps a linear pull).
  auto reweight = [&](bool cauchy) {
    for (std::size_t i = 0; i < uvz.size(); ++i) {
      const double r = std::abs(uvz[i].z() - height_at(c, uvz[i]));
      if (!std::isfinite(r)) w[i] = 0;
      else if (cauchy) w[i] = 1.0 / std::sqrt(1.0 + (r / (kCauchyScale * huber)) * (r / (kCauchyScale * huber)));
      else w[i] = r > huber ? std::sqrt(huber / r) : 1.0;
    }
  };
  reweight(false);
  Eigen::VectorXd x(Eigen::Index(c.params.size()));
  for (std::size_t k = 0; k < c.params.size(); ++k) x(Eigen::Index(k)) = get(c, c.params[k]);
  for (int round = 0; round < kIrlsRounds; ++round) {
    SurfaceFunctor fun{&uvz, &w, &c};
    Eigen::NumericalDiff<SurfaceFunctor> nd(fun);
    Eigen::LevenbergMarquardt<Eigen::NumericalDiff<SurfaceFunctor>, double> lm(nd);
    lm.parameters.maxfev = kMaxEvaluations;
    lm.minimize(x);
    for (std::size_t k = 0; k < c.params.size(); ++k) put(c, c.params[k], x(Eigen::Index(k)));
    for (std::size_t k = 0; k < c.params.size(); ++k) x(Eigen::Index(k)) = get(c, c.params[k]);
    reweight(true);
  }
}

// Sample points off the model's ridges (plan distance `clear` m or more), ridges of the kinds
// in `unmasked` not counted; the whole sample when fewer than 20 are left.
std::vector<Eigen::Vector3d> slope_points(const RoofModel& m, const std::vector<Eigen::Vector3d>& uvz, double clear,
                                          const std::vector<RidgeKind>& unmasked = {});

// The ridges a crease run places: masking them at their start place while the run is searched
// would hide the very points that say where they stand.
std::vector<RidgeKind> ridges_placed_by(Param p, RoofForm f) {
  if (p == Param::gable_run) return {RidgeKind::gable};
  if (p == Param::end_run && f == RoofForm::hip) return {RidgeKind::hip};
  if (p == Param::end_run && f == RoofForm::gable_hip) return {RidgeKind::corner, RidgeKind::gable};
  return {};
}

// The truncated Huber cost of the sample with parameter p set to x.
double cost_with(const Candidate& c, Param p, double x, const std::vector<Eigen::Vector3d>& uvz, double huber) {
  Candidate m = c;
  put(m, p, x);
  double cost = 0;
  for (const auto& q : uvz) {
    const double h = height_at(m, q);
    cost += huber_cost(std::isfinite(h) ? std::clamp(q.z() - h, -kTruncateM, kTruncateM) : kTruncateM, huber);
  }
  return cost;
}

// The runs where faces meet (end faces, gable foot) move the crease lines: the cost is piecewise
// in them and LM's numeric derivative sees little, so each is first set by a grid search. The
// ridge solid on a crease stands over both faces, so every crease under it costs the same: the
// run is the middle of the grid's lowest plateau, not its first step.
void refine_runs(Candidate& c, const std::vector<Eigen::Vector3d>& sample, const RoofFitSettings& st) {
  const double Y = c.model.half_depth, X = c.model.half_length;
  for (Param p : {Param::end_run, Param::gable_run}) {
    if (std::find(c.params.begin(), c.params.end(), p) == c.params.end()) continue;
    const std::vector<Eigen::Vector3d> uvz = slope_points(c.model, sample, st.ridge_clear_m, ridges_placed_by(p, c.model.form));
    const double lo = p == Param::end_run ? 0.5 * Y : 0.1 * Y;
    const double hi = p == Param::end_run ? std::min(X, 1.6 * Y) : kMaxGableRunShare * std::min(c.model.end_run, X);
    std::array<double, kRunGridSteps + 1> cost{};
    auto at = [&](double k) { return lo + (hi - lo) * k / double(kRunGridSteps); };
    for (std::size_t k = 0; k <= kRunGridSteps; ++k) cost[k] = cost_with(c, p, at(double(k)), uvz, st.huber_m);
    const auto best = std::size_t(std::min_element(cost.begin(), cost.end()) - cost.begin());
    const double level = cost[best] * (1 + kPlateauShare);
    std::size_t first = best, last = best;
    while (first > 0 && cost[first - 1] <= level) --first;
    while (last < kRunGridSteps && cost[last + 1] <= level) ++last;
    put(c, p, at(0.5 * double(first + last)));
  }
}

struct Score {
  double criterion = 0, rms = 0;
};
Score score(const RoofModel& m, const std::vector<Eigen::Vector3d>& uvz, std::size_t params, const RoofFitSettings& st) {
  double cost = 0, ss = 0;
  std::size_t n = 0;
  for (const auto& p : uvz) {
    const double h = m.height(p.x(), p.y());
    const double r = std::isfinite(h) ? p.z() - h : 1.0;
    cost += huber_cost(std::clamp(r, -kTruncateM, kTruncateM), st.huber_m);
    if (std::abs(r) < st.inlier_m) ss += r * r, ++n;
  }
  return {cost + kHalfLnN * double(params) * std::log(double(std::max<std::size_t>(uvz.size(), 2))),
          n ? std::sqrt(ss / double(n)) : 1.0};
}

// Initial heights from the top points: eave from the band inside the eave edge, rise to the top.
void initial_heights(RoofModel& m, const std::vector<Eigen::Vector3d>& uvz) {
  std::vector<double> eave, upper, lower;
  for (const auto& p : uvz) {
    const double a = std::abs(p.x()), b = std::abs(p.y());
    if (a <= m.half_length && b <= m.half_depth) {
      upper.push_back(p.z());
      if (std::min(m.half_length - a, m.half_depth - b) < 0.5) eave.push_back(p.z());
    } else if (std::min(m.lower_half_length - a, m.lower_half_depth - b) < 0.5) {
      lower.push_back(p.z());
    }
  }
  auto quantile = [](std::vector<double> v, double q) {
    if (v.empty()) return 0.0;
    const auto k = std::size_t(q * double(v.size() - 1));
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
    return v[k];
  };
  m.eave_z = quantile(eave, 0.5);
  m.rise = std::max(kMinRise, quantile(upper, 0.97) - m.eave_z - 0.3);
  m.concavity = 0.1;
  if (m.double_eave) {
    m.lower_eave_z = quantile(lower, 0.5);
    m.lower_slope = 0.45;
  }
}

std::vector<Candidate> candidates_for(const RoofModel& base, bool double_possible) {
  std::vector<Candidate> out;
  const double Y = base.half_depth;
  for (bool dbl : {false, true}) {
    if (dbl && !double_possible) continue;
    for (RoofForm f : {RoofForm::gable, RoofForm::hip, RoofForm::gable_hip, RoofForm::pyramid}) {
      if (dbl && f == RoofForm::gable) continue;  // no double-eave gable types
      // One start (end faces at the front's pitch, the gable foot half way): refine_runs' grid
      // search then places the creases.
      Candidate c{base, {Param::eave_z, Param::rise, Param::concavity}};
      c.model.form = f;
      c.model.double_eave = dbl;
      c.model.roof_type = roof_type_of(f, dbl);
      c.model.end_run = Y;
      c.model.gable_run = 0.5 * Y;
      if (f != RoofForm::gable) c.params.push_back(Param::upturn);
      if (f == RoofForm::hip || f == RoofForm::gable_hip) c.params.push_back(Param::end_run);
      if (f == RoofForm::gable_hip) c.params.push_back(Param::gable_run);
      if (dbl) c.params.insert(c.params.end(), {Param::lower_eave_z, Param::lower_slope});  // the skirt is narrow: straight
      out.push_back(std::move(c));
    }
  }
  return out;
}

// How high a main ridge stands over the gable roof's crest: the median over kRidgeStretchM
// stretches of its middle kRidgeMiddleShare (clear of the wen shou) of the points' median height
// within kRidgeHalfWidthM of the crest line, over the model there (a solid's top fills most of
// that width; a stray return or a crown over the roof does not move a median). None with fewer
// than kMinRidgeStretches stretches seen.
std::optional<double> main_ridge_stand(const RoofModel& m, const std::vector<Eigen::Vector3d>& all_uvz) {
  std::map<int, std::vector<double>> heights;
  const double half = kRidgeMiddleShare * m.main_ridge_half();
  for (const auto& p : all_uvz)
    if (std::abs(p.y()) <= kRidgeHalfWidthM && std::abs(p.x()) <= half)
      heights[int(std::floor(p.x() / kRidgeStretchM))].push_back(p.z() - m.height(p.x(), 0.0));
  if (heights.size() < kMinRidgeStretches) return std::nullopt;
  std::vector<double> v;
  for (auto& [k, h] : heights) v.push_back(median(std::move(h)));
  log_debug("main ridge stand: {} stretches, median {:.3f} m", v.size(), median(v));
  return median(v);
}

// Wall points in one kWallBinM bin of their distance from the middle: how many, and how far they
// reach across the roof and up.
struct WallBin {
  std::size_t n = 0;
  double v_lo = INFINITY, v_hi = -INFINITY, z_lo = INFINITY, z_hi = -INFINITY;
  void add(const Eigen::Vector3d& p) {
    ++n;
    v_lo = std::min(v_lo, p.y()), v_hi = std::max(v_hi, p.y()), z_lo = std::min(z_lo, p.z()), z_hi = std::max(z_hi, p.z());
  }
  void add(const WallBin& o) {
    n += o.n;
    v_lo = std::min(v_lo, o.v_lo), v_hi = std::max(v_hi, o.v_hi), z_lo = std::min(z_lo, o.z_lo), z_hi = std::max(z_hi, o.z_hi);
  }
};

struct WallFace {
  std::optional<double> at;  // distance from the middle (m); none when no wall is seen
  std::size_t points = 0;
};

// A wall's face: the densest bin with its neighbours, at their weighted middle, when they hold
// kMinWallPoints reaching kWallMinWidthM across and kWallMinHeightM up (a wall is a plane; a
// column, a trunk or a few stray returns are none).
WallFace wall_face(const std::map<int, WallBin>& bins) {
  if (bins.empty()) return {};
  const auto d = std::max_element(bins.begin(), bins.end(), [](const auto& x, const auto& y) { return x.second.n < y.second.n; });
  WallBin all;
  double sum = 0;
  for (int k = d->first - 1; k <= d->first + 1; ++k)
    if (const auto it = bins.find(k); it != bins.end()) all.add(it->second), sum += double(it->second.n) * (k + 0.5) * kWallBinM;
  const bool wall = all.n >= kMinWallPoints && all.v_hi - all.v_lo >= kWallMinWidthM && all.z_hi - all.z_lo >= kWallMinHeightM;
  return {wall ? std::optional<double>(sum / double(all.n)) : std::nullopt, all.n};
}

// SO (roof overhangs its gable walls) or SF: where the gable walls stand under the roof ends.
// Wall points: within kWallSearchM inside (kWallOutsideM outside) the roof's end, over its middle
// kWallMiddleShare, above the eave and at least kUnderRoofM under the roof: an SO roof's
// bargeboards hang at its verge that deep and are no wall. With both ends' walls seen the
// overhang is the roof's half length less half the walls' distance apart, which a frame shifted
// along the ridge leaves alone; with one, its face's distance from the middle.
std::string gable_subtype(const RoofModel& m, const std::vector<Eigen::Vector3d>& all_uvz, const RoofFitSettings& st,
                          std::string& note) {
  std::array<std::map<int, WallBin>, 2> bins;  // the −u and +u ends
  std::map<int, WallBin> both;
  for (const auto& p : all_uvz) {
    const double a = std::abs(p.x());
    if (a < m.half_length - kWallSearchM || a > m.half_length + kWallOutsideM || std::abs(p.y()) > kWallMiddleShare * m.half_depth)
      continue;
    const double h = m.height(std::min(a, m.half_length - 1e-6), p.y());
    if (!(p.z() > m.eave_z && p.z() < h - kUnderRoofM)) continue;
    const int k = int(std::floor(a / kWallBinM));
    bins[p.x() > 0][k].add(p);
    both[k].add(p);
  }
  const WallFace lo = wall_face(bins[0]), hi = wall_face(bins[1]), any = wall_face(both);
  // Both ends seen: each face holds kWallEndShare of the other's points.
  const bool two = lo.at && hi.at && std::min(lo.points, hi.points) >= kWallEndShare * double(std::max(lo.points, hi.points));
  if (!two && !any.at) {
    note = "gable walls not seen: SO assumed (SO, SF and SG differ there)";
    return "SO";
  }
  const double overhang = m.half_length - (two ? 0.5 * (*lo.at + *hi.at) : *any.at);
  note = fmt::format("roof overhangs its gable walls by {:.2f} m{}", overhang, two ? "" : " (one end's wall seen)");
  return overhang > st.so_overhang_m ? "SO" : "SF";
}

// Plan distance from (u, v) to the nearest ridge polyline.
double ridge_distance(const std::vector<RidgeLine>& ridges, double u, double v) {
  double best = std::numeric_limits<double>::infinity();
  const Eigen::Vector2d q(u, v);
  for (const RidgeLine& r : ridges)
    for (std::size_t i = 1; i < r.points.size(); ++i) {
      const Eigen::Vector2d a = r.points[i - 1].head<2>(), b = r.points[i].head<2>();
      const Eigen::Vector2d d = b - a;
      const double t = std::clamp((q - a).dot(d) / std::max(d.squaredNorm(), 1e-12), 0.0, 1.0);
      best = std::min(best, (a + t * d - q).norm());
    }
  return best;
}

std::vector<Eigen::Vector3d> slope_points(const RoofModel& m, const std::vector<Eigen::Vector3d>& uvz, double clear,
                                          const std::vector<RidgeKind>& unmasked) {
  std::vector<RidgeLine> ridges = ridge_lines(m);
  std::erase_if(ridges, [&](const RidgeLine& r) { return std::find(unmasked.begin(), unmasked.end(), r.kind) != unmasked.end(); });
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : uvz) {
    const double out_u = std::abs(p.x()) - m.half_length, out_v = std::abs(p.y()) - m.half_depth;
    const bool hang = m.double_eave && std::max(out_u, out_v) > 0 && std::max(out_u, out_v) < kHangBandM;
    if (!hang && ridge_distance(ridges, p.x(), p.y()) >= clear) out.push_back(p);
  }
  return out.size() >= 20 ? out : uvz;
}

void slope_rms(RoofFit& fit, const std::vector<Eigen::Vector3d>& uvz, const RoofFitSettings& st) {
  const auto ridges = ridge_lines(fit.model);
  std::vector<double> ss(8, 0.0);
  fit.face_points.assign(8, 0);
  std::size_t total = 0, in = 0;
  double all = 0;
  for (const auto& p : uvz) {
    int face = -1;
    const double h = fit.model.height(p.x(), p.y(), &face);
    if (!std::isfinite(h) || ridge_distance(ridges, p.x(), p.y()) < st.ridge_clear_m) continue;
    ++total;
    const double r = p.z() - h;
    if (std::abs(r) >= st.inlier_m) continue;
    ++in;
    all += r * r;
    ss[std::size_t(face)] += r * r;
    ++fit.face_points[std::size_t(face)];
  }
  fit.face_rms_m.assign(8, std::numeric_limits<double>::quiet_NaN());
  for (std::size_t f = 0; f < 8; ++f)
    if (fit.face_points[f]) fit.face_rms_m[f] = std::sqrt(ss[f] / double(fit.face_points[f]));
  fit.rms_m = in ? std::sqrt(all / double(in)) : 0.0;
  fit.inlier_fraction = total ? double(in) / double(total) : 0.0;
}

// The model's frame and eave rectangles from the footprint (local plan coordinates of the top).
RoofModel frame_model(const TopSurface& top, const Footprint& fp) {
  RoofModel base;
  base.origin = top.origin + Eigen::Vector3d(fp.centre.x(), fp.centre.y(), 0);
  base.axis = fp.axis;
  base.half_length = fp.upper_half.x();
  base.half_depth = fp.upper_half.y();
  base.lower_half_length = fp.outer_half.x();
  base.lower_half_depth = fp.outer_half.y();
  return base;
}

// Top points of the region in the model's frame, inside its outer eave rectangle.
std::vector<Eigen::Vector3d> frame_points(const RoofModel& base, const TopSurface& top, const RoofRegion& region) {
  std::vector<Eigen::Vector3d> uvz;
  const double X = std::max(base.half_length, base.lower_half_length), Y = std::max(base.half_depth, base.lower_half_depth);
  for (const auto& p : region.top_points) {
    const Eigen::Vector3d f = base.to_frame(top.origin + p);
    if (std::abs(f.x()) <= X && std::abs(f.y()) <= Y) uvz.push_back(f);
  }
  return uvz;
}

// Every k-th point, k the smallest that leaves at most `most`.
std::vector<Eigen::Vector3d> thinned(const std::vector<Eigen::Vector3d>& uvz, std::size_t most) {
  const std::size_t stride = std::max<std::size_t>(1, (uvz.size() + most - 1) / std::max<std::size_t>(most, 1));
  std::vector<Eigen::Vector3d> out;
  for (std::size_t i = 0; i < uvz.size(); i += stride) out.push_back(uvz[i]);
  return out;
}

struct Fitted {
  std::vector<Candidate> cands;
  std::vector<std::pair<Score, std::size_t>> scored;  // best criterion first (ties: candidate order)
};

// Every candidate form fitted to the sample: surface, then the slopes alone with the creases
// placed; scored for model selection.
Fitted fit_candidates(const RoofModel& base, bool double_possible, const std::vector<Eigen::Vector3d>& sample,
                      const RoofFitSettings& st) {
  Fitted out{candidates_for(base, double_possible), {}};
  std::vector<Score> scores(out.cands.size());
  // The candidates are independent: fitted in parallel, each written to its own slot.
  tbb::parallel_for(std::size_t(0), out.cands.size(), [&](std::size_t i) {
    Candidate& c = out.cands[i];
    initial_heights(c.model, sample);
    fit_surface(c, sample, st.huber_m);
    // The slopes alone: the ridge solids and what stands on them are not the surface.
    c.model.upturn = 0;  // the corner beasts lift it in the first pass
    refine_runs(c, sample, st);
    fit_surface(c, slope_points(c.model, sample, st.ridge_clear_m), st.huber_m);
    scores[i] = score(c.model, sample, c.params.size(), st);
  });
  for (std::size_t i = 0; i < out.cands.size(); ++i) out.scored.push_back({scores[i], i});
  std::sort(out.scored.begin(), out.scored.end(), [](const auto& a, const auto& b) {
    return a.first.criterion != b.first.criterion ? a.first.criterion < b.first.criterion : a.second < b.second;
  });
  return out;
}

// The frame's yaw and plan shift (and the shape with them) fitted to the slopes of `best`:
// the pose that moves the sample into the frame the roof stands in. A gable roof's ends do not
// fix it along its length: no shift along u there.
Eigen::Vector3d refine_frame(const Candidate& best, const std::vector<Eigen::Vector3d>& sample, const RoofFitSettings& st) {
  Candidate c = best;
  c.params.push_back(Param::yaw);
  c.params.push_back(Param::shift_v);
  if (c.model.form != RoofForm::gable) c.params.push_back(Param::shift_u);
  fit_surface(c, slope_points(c.model, sample, st.ridge_clear_m), st.huber_m);
  return c.pose;
}

}  // namespace

RoofFit fit_roof(const Cloud& cloud, const RoofFitSettings& st) {
  RoofFit fit;
  const TopSurface top = top_surface(cloud, st.cell_m, st.top_layer_m);
  fit.ground_z = top.origin.z() + top.ground_z;
  const RoofRegion region = roof_region(top, st.min_roof_height_m, st.min_roof_area_m2);
  if (!region.found) {
    fit.reason = "no roof found: " + region.reason;
    return fit;
  }
  Footprint fp = footprint(top, region, st.min_step_m);
  RoofModel base = frame_model(top, fp);
  std::vector<Eigen::Vector3d> uvz = frame_points(base, top, region), sample = thinned(uvz, st.max_fit_points);
  Fitted fitted = fit_candidates(base, fp.double_eave, sample, st);
  // The axis the slopes say (the footprint's edges leave it a few tenths of a degree off; a
  // gable roof's slopes fix it ten times better), the eave edges measured again across it, then
  // every candidate again in that frame.
  const Eigen::Vector3d pose = refine_frame(fitted.cands[fitted.scored.front().second], sample, st);
  log_debug("roof frame from the slopes: turned {:.3f}°, shifted {:.3f} m along, {:.3f} m across", pose.x() * 180 / M_PI,
            pose.y(), pose.z());
  if (std::abs(pose.x()) * std::max(base.lower_half_length, base.half_length) > kFrameMovedM ||
      pose.tail<2>().norm() > kFrameMovedM) {
    Footprint turned = fp;
    turned.centre = (base.to_survey(Eigen::Vector3d(pose.y(), pose.z(), 0)) - top.origin).head<2>();
    turned.axis = base.axis + pose.x();
    fp = footprint(top, region, st.min_step_m, &turned);
    // The slopes fix the centre across the ridge (and along it but on a gable roof, whose ends
    // are only edges) better than one pulled eave edge does: the edges give the half sizes.
    const Eigen::Vector2d along(std::cos(turned.axis), std::sin(turned.axis));
    const Eigen::Vector2d moved = fp.centre - turned.centre;
    const bool gable = fitted.cands[fitted.scored.front().second].model.form == RoofForm::gable;
    fp.centre = turned.centre + (gable ? Eigen::Vector2d(moved.dot(along) * along) : Eigen::Vector2d::Zero());
    base = frame_model(top, fp);
    uvz = frame_points(base, top, region);
    sample = thinned(uvz, st.max_fit_points);
    fitted = fit_candidates(base, fp.double_eave, sample, st);
  }
  const std::vector<Candidate>& cands = fitted.cands;
  const auto& scored = fitted.scored;
  fit.top_points = uvz.size();
  for (const auto& [sc, i] : scored) {
    const Candidate& c = cands[i];
    const bool seen = std::any_of(fit.types.begin(), fit.types.end(), [&](const RoofTypeFit& t) { return t.roof_type == c.model.roof_type; });
    if (!seen) fit.types.push_back({c.model.roof_type, sc.criterion, sc.rms, int(c.params.size())});
  }
  std::size_t chosen = scored.front().second;
  if (!st.roof_type.empty()) {
    const RoofForm want = form_of_roof_type(st.roof_type);
    const bool dbl = is_double_eave(st.roof_type);
    const auto it = std::find_if(scored.begin(), scored.end(), [&](const auto& s) {
      return cands[s.second].model.form == want && cands[s.second].model.double_eave == dbl;
    });
    if (it == scored.end()) {  // a double eave given but no upper eave step in the cloud
      const auto single = std::find_if(scored.begin(), scored.end(), [&](const auto& s) { return cands[s.second].model.form == want; });
      fit.warning = fmt::format("roof_type {} is given but the cloud shows no upper eave over a lower skirt; fitted as a "
                                "single eave (RMS {:.3f} m)", st.roof_type, single->first.rms);
      chosen = single->second;
    } else if (it != scored.begin()) {
      fit.warning = fmt::format("roof_type {} is given but the cloud fits {} better (RMS {:.3f} m against {:.3f} m); {} is used",
                                st.roof_type, cands[scored.front().second].model.roof_type, scored.front().first.rms,
                                it->first.rms, st.roof_type);
      chosen = it->second;
    } else {
      chosen = it->second;
    }
  }
  fit.model = cands[chosen].model;
  std::string note;
  if (fit.model.form == RoofForm::gable && st.roof_type.empty()) {
    std::vector<Eigen::Vector3d> all;  // every point, not only the top: the walls stand under the roof
    all.reserve(top.points.size());
    for (const auto& q : top.points) all.push_back(fit.model.to_frame(top.origin + q));
    const std::optional<double> stand = main_ridge_stand(fit.model, all);
    if (stand && *stand < kRoundRidgeMaxStandM) {
      fit.model.roof_type = "SG";
      note = fmt::format("no main ridge over the crest (the points along it lie {:.2f} m under it): a round ridge", -*stand);
    } else {
      fit.model.roof_type = gable_subtype(fit.model, all, st, note);
      if (stand) note += fmt::format("; a main ridge {:.2f} m over the crest", *stand);
    }
  }
  else if (!st.roof_type.empty())
    fit.model.roof_type = st.roof_type;
  slope_rms(fit, uvz, st);
  if (fit.model.rise < 2 * kMinRise || fit.inlier_fraction < 0.5) {
    fit.reason = fmt::format("no roof found: the top surface ({:.0f} m² at {:.1f} m over the ground) is not a sloped roof "
                             "(rise {:.2f} m, {:.0f} % of its points within {:.2f} m of the best roof)",
                             region.area_m2, region.height_m, fit.model.rise, 100 * fit.inlier_fraction, st.inlier_m);
    return fit;
  }
  fit.status = RoofFitStatus::found;
  fit.reason = fmt::format("{} ({}{}){}", fit.model.roof_type, to_string(fit.model.form), fit.model.double_eave ? ", double eave" : "",
                           note.empty() ? "" : "; " + note);
  return fit;
}

}  // namespace jishou
