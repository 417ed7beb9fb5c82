// Eave rectangles from the roof region: minimum-area rectangle, side line fits, upper eave step.
#include "roof/footprint.hpp"
#include "roof/robust_line.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <opencv2/imgproc.hpp>

#include "library/log.hpp"

namespace jishou {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kStripM = 0.5;         // side samples: one per strip this wide along the side
constexpr double kSideShare = 0.7;      // strips over the central share of a side (corners carry beasts)
constexpr double kLineHuberM = 0.05;    // Huber threshold of the side line fits
constexpr double kStepBinM = 0.1;       // bins of the inward sweep looking for the upper eave
constexpr double kStepShare = 0.6;      // a side has an upper eave when this share of its strips shows the step
constexpr int kRefineRounds = 2;
constexpr double kOutsideDepthM = 0.2;  // the inward sweep starts this far outside the outer edge (m)
constexpr double kSweepShare = 0.5;     // and reaches this share of the half-size across the side
constexpr double kMinEaveStepM = 0.3;   // an upper eave lies at least this far inside the outer one (m)
constexpr int kLineRounds = 10;        // reweightings of the side line fits

struct Frame {
  Eigen::Vector2d c;
  double axis;
  Eigen::Vector2d uv(const Eigen::Vector3d& p) const {
    const double co = std::cos(axis), si = std::sin(axis);
    const Eigen::Vector2d d = p.head<2>() - c;
    return {co * d.x() + si * d.y(), -si * d.x() + co * d.y()};
  }
};

// Side k: outward coordinate w and the coordinate t along the side (0 −v, 1 +v, 2 +u, 3 −u).
Eigen::Vector2d side_coords(const Eigen::Vector2d& uv, int k) {
  switch (k) {
    case 0: return {-uv.y(), uv.x()};
    case 1: return {uv.y(), uv.x()};
    case 2: return {uv.x(), uv.y()};
    default: return {-uv.x(), uv.y()};
  }
}

struct Line {
  bool ok = false;
  double offset = 0, beta = 0;  // w = offset + beta t
  std::size_t n = 0;
};

// Huber-IRLS straight line w = offset + beta t through the samples (t, w).
Line side_line(const std::vector<Eigen::Vector2d>& s) {
  const RobustLine r = robust_line(s, kLineHuberM, kLineRounds);
  return {r.ok, r.a, r.b, r.n};
}

// Huber-IRLS location of the samples' w (a side line held parallel to the frame's axis), from
// their median.
Line level_line(const std::vector<Eigen::Vector2d>& s) {
  if (s.empty()) return {};
  std::vector<double> w;
  for (const auto& q : s) w.push_back(q.y());
  std::nth_element(w.begin(), w.begin() + std::ptrdiff_t(w.size() / 2), w.end());
  double x = w[w.size() / 2];
  for (int round = 0; round < kLineRounds; ++round) {
    double num = 0, den = 0;
    for (const auto& q : s) {
      const double r = std::abs(q.y() - x), wt = r > kLineHuberM ? kLineHuberM / r : 1.0;
      num += wt * q.y(), den += wt;
    }
    x = num / den;
  }
  return {true, x, 0.0, s.size()};
}

// The outer edge of side k: per strip the second-outermost top point, then a robust line (held
// parallel to the frame's axis when `level`).
Line outer_edge(const std::vector<Eigen::Vector3d>& pts, const Frame& f, int k, double along_half, bool level = false) {
  const double reach = kSideShare * along_half;
  std::map<int, std::pair<Eigen::Vector2d, Eigen::Vector2d>> strips;  // two outermost (t, w)
  const Eigen::Vector2d none(0, -std::numeric_limits<double>::infinity());
  for (const auto& p : pts) {
    const Eigen::Vector2d tw = side_coords(f.uv(p), k).reverse();  // (t, w)
    if (std::abs(tw.x()) > reach) continue;
    auto [it, fresh] = strips.try_emplace(int(std::floor(tw.x() / kStripM)), none, none);
    auto& [first, second] = it->second;
    if (tw.y() > first.y()) second = first, first = tw;
    else if (tw.y() > second.y()) second = tw;
  }
  std::vector<Eigen::Vector2d> s;
  for (const auto& [key, two] : strips)
    if (std::isfinite(two.second.y())) s.push_back(two.second);
  return level ? level_line(s) : side_line(s);
}

// The upper eave of side k: sweeping inward from the outer edge, the first place the top rises
// by min_step over everything outside it.
Line upper_edge(const std::vector<Eigen::Vector3d>& pts, const Frame& f, int k, double along_half, double across_half,
                const Line& outer, double min_step) {
  const double reach = kSideShare * along_half;
  std::map<int, std::map<int, std::vector<std::pair<double, double>>>> bins;  // strip → bin → (w, z)
  for (const auto& p : pts) {
    const Eigen::Vector2d tw = side_coords(f.uv(p), k).reverse();
    if (std::abs(tw.x()) > reach) continue;
    const double depth = outer.offset + outer.beta * tw.x() - tw.y();  // inward from the outer edge
    if (depth < -kOutsideDepthM || depth > kSweepShare * across_half) continue;
    bins[int(std::floor(tw.x() / kStripM))][int(std::floor(depth / kStepBinM))].push_back({tw.y(), p.z()});
  }
  const std::size_t strips_total = bins.size();
  std::vector<Eigen::Vector2d> s;
  for (const auto& [strip, by_depth] : bins) {
    double level = -std::numeric_limits<double>::infinity();
    int seen = 0;
    for (const auto& [bin, wz] : by_depth) {
      double zmax = -std::numeric_limits<double>::infinity();
      for (const auto& q : wz) zmax = std::max(zmax, q.second);
      if (seen >= 3 && zmax > level + min_step) {
        double w = -std::numeric_limits<double>::infinity();
        for (const auto& q : wz)
          if (q.second > level + min_step) w = std::max(w, q.first);
        s.emplace_back((double(strip) + 0.5) * kStripM, w);
        break;
      }
      level = std::max(level, zmax);
      ++seen;
    }
  }
  Line L = side_line(s);
  if (double(s.size()) < kStepShare * double(strips_total)) L.ok = false;
  return L;
}

Frame initial_frame(const TopSurface& top, const RoofRegion& region, Eigen::Vector2d& half) {
  std::vector<cv::Point2f> cells;
  for (int c : region.cells)
    cells.emplace_back(float(top.x0 + (c % top.nx + 0.5) * top.cell), float(top.y0 + (c / top.nx + 0.5) * top.cell));
  const cv::RotatedRect rr = cv::minAreaRect(cells);
  double axis = rr.angle * kPi / 180.0;
  half = Eigen::Vector2d(rr.size.width / 2.0, rr.size.height / 2.0);
  if (half.x() < half.y()) axis += kPi / 2, std::swap(half.x(), half.y());
  return {Eigen::Vector2d(rr.center.x, rr.center.y), std::remainder(axis, kPi)};
}

// New frame from four side lines: rotation from their slopes (unless `turn` is false), centre and
// half sizes from offsets.
Frame apply_sides(const Frame& f, const Line (&L)[4], Eigen::Vector2d& half, bool turn = true) {
  const double sign[4] = {-1, 1, -1, 1};  // d(axis) = sign · beta (see side_coords)
  double num = 0, den = 0;
  for (int k = 0; k < 4; ++k)
    if (L[k].ok) num += sign[k] * std::atan(L[k].beta) * double(L[k].n), den += double(L[k].n);
  const double d_axis = den > 0 && turn ? num / den : 0.0;
  const double du = 0.5 * (L[2].offset - L[3].offset), dv = 0.5 * (L[1].offset - L[0].offset);
  half = Eigen::Vector2d(0.5 * (L[2].offset + L[3].offset), 0.5 * (L[0].offset + L[1].offset));
  const double co = std::cos(f.axis), si = std::sin(f.axis);
  return {f.c + Eigen::Vector2d(co * du - si * dv, si * du + co * dv), f.axis + d_axis};
}

}  // namespace

Footprint footprint(const TopSurface& top, const RoofRegion& region, double min_step, const Footprint* axis_from) {
  Eigen::Vector2d half;
  Frame f = axis_from ? Frame{axis_from->centre, axis_from->axis} : initial_frame(top, region, half);
  if (axis_from) half = axis_from->outer_half;
  const auto& pts = region.top_points;
  for (int round = 0; round < (axis_from ? 1 : kRefineRounds); ++round) {
    Line L[4];
    for (int k = 0; k < 4; ++k) L[k] = outer_edge(pts, f, k, k < 2 ? half.x() : half.y(), axis_from != nullptr);
    for (int k = 0; k < 4; ++k)
      log_debug("footprint: side {} at {:.3f} m, turned {:.4f}, {} strips", k, L[k].offset, L[k].beta, L[k].n);
    if (!(L[0].ok && L[1].ok && L[2].ok && L[3].ok)) break;
    f = apply_sides(f, L, half, !axis_from);
  }
  Footprint fp;
  fp.outer_half = half;
  fp.upper_half = half;
  Line outer[4], upper[4];
  bool all = true;
  for (int k = 0; k < 4; ++k) {
    outer[k] = outer_edge(pts, f, k, k < 2 ? half.x() : half.y(), axis_from != nullptr);
    if (outer[k].ok)
      upper[k] = upper_edge(pts, f, k, k < 2 ? half.x() : half.y(), k < 2 ? half.y() : half.x(), outer[k], min_step);
    all = all && outer[k].ok && upper[k].ok && upper[k].offset < outer[k].offset - kMinEaveStepM;
  }
  if (all) {
    Eigen::Vector2d upper_half;
    const Frame fu = apply_sides(f, upper, upper_half);
    fp.double_eave = true;
    fp.upper_half = upper_half;
    // The outer rectangle about the upper eave's centre (the roof is symmetric about it).
    fp.outer_half = Eigen::Vector2d(0.5 * (outer[2].offset + outer[3].offset), 0.5 * (outer[0].offset + outer[1].offset));
    f = Frame{fu.c, f.axis};
  }
  if (fp.upper_half.x() < fp.upper_half.y()) {  // keep u along the long side of the upper eave
    f.axis += kPi / 2;
    std::swap(fp.upper_half.x(), fp.upper_half.y());
    std::swap(fp.outer_half.x(), fp.outer_half.y());
  }
  fp.centre = f.c;
  fp.axis = std::remainder(f.axis, 2 * kPi);
  return fp;
}

}  // namespace jishou
