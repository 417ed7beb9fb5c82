// The parametric roof height field, its ridges, eave corners and sides, and its JSON.
#include "roof/roof_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "library/error.hpp"

namespace jishou {

std::string_view to_string(RoofForm f) {
  switch (f) {
    case RoofForm::gable: return "gable";
    case RoofForm::hip: return "hip";
    case RoofForm::gable_hip: return "gable_hip";
    case RoofForm::pyramid: return "pyramid";
  }
  return "?";
}

std::string roof_type_of(RoofForm f, bool dbl) {
  switch (f) {
    case RoofForm::gable: return "SO";
    case RoofForm::hip: return dbl ? "DH" : "SH";
    case RoofForm::gable_hip: return dbl ? "DG" : "SA";
    case RoofForm::pyramid: return dbl ? "DP" : "SP";
  }
  return "SO";
}

RoofForm form_of_roof_type(const std::string& rt) {
  if (rt == "DH" || rt == "SH") return RoofForm::hip;
  if (rt == "DG" || rt == "SA") return RoofForm::gable_hip;
  if (rt == "DP" || rt == "SP") return RoofForm::pyramid;
  if (rt == "SO" || rt == "SG" || rt == "SF") return RoofForm::gable;
  throw UsageError(fmt::format("'{}' is not a roof type (DH DG DP SH SA SP SO SG SF)", rt));
}

bool is_double_eave(const std::string& rt) { return !rt.empty() && rt[0] == 'D'; }

double lift_profile(double t, double c) { return t + c * (t * t - t); }

bool RoofModel::has_main_ridge() const { return form != RoofForm::pyramid && roof_type != "SG"; }

double RoofModel::main_ridge_half() const {
  switch (form) {
    case RoofForm::gable: return half_length;
    case RoofForm::hip: return std::max(0.0, half_length - end_run);
    case RoofForm::gable_hip: return std::max(0.0, half_length - gable_run);
    case RoofForm::pyramid: return 0.0;
  }
  return 0.0;
}

double RoofModel::height(double u, double v, int* face) const {
  const double a = std::abs(u), b = std::abs(v);
  if (a <= half_length && b <= half_depth) {
    const double tf = std::clamp((half_depth - b) / half_depth, 0.0, 1.0);
    double h = rise * lift_profile(tf, concavity);
    int f = v < 0 ? 0 : 1;
    if (form != RoofForm::gable) {
      const double de = half_length - a;
      const double run = form == RoofForm::pyramid ? half_length : end_run;
      if (form != RoofForm::gable_hip || de < gable_run) {
        const double he = rise * lift_profile(std::clamp(de / std::max(run, 1e-6), 0.0, 1.0), concavity);
        if (he < h) h = he, f = u < 0 ? 3 : 2;
      }
      const double reach = kUpturnReach * std::min(half_length, half_depth);
      const double sigma = std::max(0.0, 1.0 - ((half_length - a) + (half_depth - b)) / reach);
      h += upturn * sigma * sigma;
    }
    if (face) *face = f;
    return eave_z + h;
  }
  if (double_eave && a <= lower_half_length && b <= lower_half_depth) {
    const double df = lower_half_depth - b, de = lower_half_length - a;
    const double d = std::min(df, de);
    if (face) *face = 4 + (df <= de ? (v < 0 ? 0 : 1) : (u < 0 ? 3 : 2));
    return lower_eave_z + lower_slope * d + lower_curve * d * d;
  }
  if (face) *face = -1;
  return std::numeric_limits<double>::quiet_NaN();
}

Eigen::Vector3d RoofModel::to_frame(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - origin;
  const double c = std::cos(axis), s = std::sin(axis);
  return {c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z()};
}

Eigen::Vector3d RoofModel::to_survey(const Eigen::Vector3d& f) const {
  const double c = std::cos(axis), s = std::sin(axis);
  return origin + Eigen::Vector3d(c * f.x() - s * f.y(), s * f.x() + c * f.y(), f.z());
}

std::string_view to_string(RidgeKind k) {
  switch (k) {
    case RidgeKind::main: return "main";
    case RidgeKind::hip: return "hip";
    case RidgeKind::corner: return "corner";
    case RidgeKind::gable: return "gable";
    case RidgeKind::lower_corner: return "lower_corner";
  }
  return "?";
}

double RidgeLine::length() const {
  double l = 0;
  for (std::size_t i = 1; i < points.size(); ++i) l += (points[i] - points[i - 1]).norm();
  return l;
}

Eigen::Vector3d RidgeLine::at(double s, Eigen::Vector3d* dir) const {
  double acc = 0;
  for (std::size_t i = 1; i < points.size(); ++i) {
    const Eigen::Vector3d d = points[i] - points[i - 1];
    const double l = d.norm();
    if (acc + l >= s || i + 1 == points.size()) {
      if (dir) *dir = d / std::max(l, 1e-12);
      return points[i - 1] + d * std::clamp((s - acc) / std::max(l, 1e-12), 0.0, 1.0);
    }
    acc += l;
  }
  if (dir) *dir = Eigen::Vector3d::UnitX();
  return points.front();
}

namespace {

constexpr double kInsideGableM = 1e-6;  // a gable ridge's heights are taken this far inside the gable (m)

// A crest from plan point p0 to p1, heights from `z(u, v)`, sampled about every `step` m.
RidgeLine crest(RidgeKind kind, bool row, const Eigen::Vector2d& p0, const Eigen::Vector2d& p1, double step,
                const RoofModel& m, bool lower = false) {
  RidgeLine r;
  r.kind = kind;
  r.carries_row = row;
  const int n = std::max(1, int(std::ceil((p1 - p0).norm() / step)));
  for (int i = 0; i <= n; ++i) {
    Eigen::Vector2d p = p0 + (p1 - p0) * (double(i) / n);
    // Sample just inside the rectangle it belongs to so the height is that rectangle's, and a gable
    // ridge (and the main ridge's ends over it) just inside the gable: the verge of the slopes it
    // stands on, not the skirt beyond it.
    const double X = lower ? m.lower_half_length : m.half_length, Y = lower ? m.lower_half_depth : m.half_depth;
    const double inward = kind == RidgeKind::gable || kind == RidgeKind::main ? kInsideGableM : 0.0;
    const Eigen::Vector2d q(std::copysign(std::min(std::abs(p.x()), X - 1e-9) - inward, p.x()),
                            std::copysign(std::min(std::abs(p.y()), Y - 1e-9), p.y()));
    r.points.emplace_back(p.x(), p.y(), m.height(q.x(), q.y()));
  }
  return r;
}

}  // namespace

std::vector<RidgeLine> ridge_lines(const RoofModel& m, double step) {
  std::vector<RidgeLine> out;
  const double X = m.half_length, Y = m.half_depth, mr = m.main_ridge_half();
  if (m.has_main_ridge()) out.push_back(crest(RidgeKind::main, false, {-mr, 0}, {mr, 0}, step, m));
  for (int sx : {-1, 1})
    for (int sy : {-1, 1}) {
      const Eigen::Vector2d corner(sx * X, sy * Y);
      switch (m.form) {
        case RoofForm::gable: out.push_back(crest(RidgeKind::gable, true, corner, {sx * X, 0}, step, m)); break;
        case RoofForm::hip:
        case RoofForm::pyramid: out.push_back(crest(RidgeKind::hip, true, corner, {sx * mr, 0}, step, m)); break;
        case RoofForm::gable_hip: {
          const double tau = std::min(1.0, m.gable_run / std::max(m.end_run, 1e-6));
          const Eigen::Vector2d foot(sx * (X - m.gable_run), sy * (Y - tau * Y));
          out.push_back(crest(RidgeKind::corner, true, corner, foot, step, m));
          RidgeLine g = crest(RidgeKind::gable, false, foot, {foot.x(), 0}, step, m);
          out.push_back(std::move(g));
          break;
        }
      }
    }
  if (m.double_eave)
    for (int sx : {-1, 1})
      for (int sy : {-1, 1}) {
        const double run = std::max(0.0, std::min(m.lower_half_length - X, m.lower_half_depth - Y));
        const Eigen::Vector2d c(sx * m.lower_half_length, sy * m.lower_half_depth);
        out.push_back(crest(RidgeKind::lower_corner, true, c, c - run * Eigen::Vector2d(sx, sy), step, m, true));
      }
  return out;
}

std::vector<EaveCorner> eave_corners(const RoofModel& m) {
  std::vector<EaveCorner> out;
  auto four = [&](double X, double Y, bool lower) {
    for (int sx : {-1, 1})
      for (int sy : {-1, 1}) {
        const double z = lower ? m.lower_eave_z : m.height(sx * (X - 1e-9), sy * (m.half_depth - 1e-9));
        out.push_back({{sx * X, sy * Y, z}, Eigen::Vector3d(sx, sy, 0).normalized(), lower});
      }
  };
  if (m.form != RoofForm::gable) four(m.half_length, m.half_depth, false);
  if (m.double_eave) four(m.lower_half_length, m.lower_half_depth, true);
  return out;
}

std::vector<EaveSide> eave_sides(const RoofModel& m) {
  std::vector<EaveSide> out;
  auto sides = [&](double X, double Y, double z, bool long_only, bool lower) {
    out.push_back({{-X, -Y, z}, {X, -Y, z}, -Eigen::Vector3d::UnitY(), lower});
    out.push_back({{X, Y, z}, {-X, Y, z}, Eigen::Vector3d::UnitY(), lower});
    if (long_only) return;
    out.push_back({{X, -Y, z}, {X, Y, z}, Eigen::Vector3d::UnitX(), lower});
    out.push_back({{-X, Y, z}, {-X, -Y, z}, -Eigen::Vector3d::UnitX(), lower});
  };
  sides(m.half_length, m.half_depth, m.eave_z, m.form == RoofForm::gable, false);
  if (m.double_eave) sides(m.lower_half_length, m.lower_half_depth, m.lower_eave_z, false, true);
  return out;
}

nlohmann::ordered_json roof_model_json(const RoofModel& m) {
  auto v3 = [](const Eigen::Vector3d& p) { return nlohmann::ordered_json::array({p.x(), p.y(), p.z()}); };
  nlohmann::ordered_json j;
  j["roof_type"] = m.roof_type;
  j["form"] = std::string(to_string(m.form));
  j["double_eave"] = m.double_eave;
  j["frame"] = {{"origin", v3(m.origin)}, {"axis_deg", m.axis * 180.0 / 3.14159265358979323846}};
  nlohmann::ordered_json p;
  p["half_length_m"] = m.half_length;
  p["half_depth_m"] = m.half_depth;
  p["eave_z_m"] = m.eave_z;
  p["rise_m"] = m.rise;
  p["concavity"] = m.concavity;
  if (m.form == RoofForm::hip || m.form == RoofForm::gable_hip) p["end_run_m"] = m.end_run;
  if (m.form == RoofForm::gable_hip) p["gable_run_m"] = m.gable_run;
  if (m.form != RoofForm::gable) p["upturn_m"] = m.upturn;
  if (m.double_eave) {
    p["lower_half_length_m"] = m.lower_half_length;
    p["lower_half_depth_m"] = m.lower_half_depth;
    p["lower_eave_z_m"] = m.lower_eave_z;
    p["lower_slope"] = m.lower_slope;
    p["lower_curve_per_m"] = m.lower_curve;
  }
  j["parameters"] = p;
  j["ridges"] = nlohmann::json::array();
  for (const RidgeLine& r : ridge_lines(m)) {
    nlohmann::ordered_json rj;
    rj["kind"] = std::string(to_string(r.kind));
    rj["carries_row"] = r.carries_row;
    rj["length_m"] = r.length();
    rj["points"] = nlohmann::json::array();
    for (const auto& q : r.points) rj["points"].push_back(v3(m.to_survey(q)));
    j["ridges"].push_back(rj);
  }
  return j;
}

}  // namespace jishou
