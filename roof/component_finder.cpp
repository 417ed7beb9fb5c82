// Components from the cloud: ridge corridors, crest profiles, bumps, slot rules, eave searches.
#include "roof/component_finder.hpp"
#include "roof/robust_line.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <set>

#include <fmt/format.h>

#include "engine/kdtree.hpp"
#include "library/log.hpp"

namespace jishou {
namespace {

constexpr double kCrestBinM = 0.02;      // crest height histogram bins (m)
constexpr double kCrestLateralM = 0.15;  // crest points: this near the solid's plan offset (m)
constexpr double kCrestMinM = 0.08, kCrestMaxM = 1.5;  // crest heights looked for over the junction (m)
constexpr double kCrestStretchM = 0.1;   // crest votes: one per stretch this long (m)
constexpr double kCrestWindowM = 0.12;   // crest line: stretch tops this near the most common height (m)
constexpr double kCrestOffsetStepM = 0.05;  // the solid's plan offset is searched in these steps (m)
constexpr double kCrestHuberM = 0.02;    // and its Huber threshold (m)
constexpr int kCrestRounds = 5;
constexpr double kCrestLowShare = 0.2;   // a dense row's crest is looked for under this share of the stretch tops …
constexpr double kCrestMinShare = 0.2;   // … and taken there when this share of the stretches show it
constexpr double kCrestMaxSlope = 0.15, kCrestSlopeStep = 0.0025;  // crest slopes over the junction searched (m per m)
constexpr std::size_t kCrestMinPoints = 10;  // a crest line needs this many points (fewer: the histogram's height)
constexpr double kWenShouEndShare = 0.25;   // a wen shou stands within this share of the main ridge from its end
// Tao shou: points beyond the eave corner from kCornerClearM to the corner reach, within
// kCornerHalfWidthM of the corner's diagonal, from kCornerDropM below to kCornerRiseM above it (m).
constexpr double kCornerClearM = 0.02, kCornerHalfWidthM = 0.5, kCornerRiseM = 0.05, kCornerDropM = 1.6;
constexpr double kTileEndDropMaxM = 0.6;  // a tile end's points reach at most this far under the eave line (m)
constexpr double kTileEndOutM = 0.02;     // its hanging part: this far out of the eave line and below the drop (m)
constexpr double kFrameMarginM = 2.0;     // points this far beyond the roof's plan half-sizes are searched (m)
constexpr double kTileEndRiseM = 0.1;    // a tile end's points reach this far over the eave line (m)
constexpr double kTileEndInsideM = 0.03; // and this far inside it and beside its hanging part (m)
constexpr double kApexRadiusM = 0.9;     // the finial stands within this plan distance of the apex
constexpr double kStrayLinkM = 0.1;      // a component's point with fewer than kStrayNeighbours others this near …
constexpr std::size_t kStrayNeighbours = 2;  // … is a stray return (edges, mixed pixels): left out of its box
constexpr double kBaseConfidence = 0.55;  // a filled slot is confident (≥ the rule's 0.5: its variants compete)
constexpr double kClarityGain = 0.4;
constexpr double kMainCrestShare = 0.3;  // main ridge crest: from the middle, this share in from each end
constexpr double kBumpTopShare = 0.1;    // a bump's height: its point this share of its points from the top
constexpr double kChuiClearRatio = 0.6;  // an innermost bump lower than this share of the row is no chui shou
constexpr std::size_t kChuiRowToCompare = 3;  // a chui shou is told from the row's beasts when it has this many …
constexpr double kChuiOverRow = 1.3, kChuiLongerThanRow = 1.8;  // … standing this much taller or longer than their median
// A ridge component's base is level (on a sloping ridge it sits on a seat): its foot is where the
// crest under it is highest, and its floor lies kFloorUnderCrestM under that (m). 0: the crest
// itself, the finder's own bound of a component (its points stand over the crest); 0.02 and
// 0.04 m placed fewer over roof_bench's seeds 5, 21 and 33 (156.3 and 153.2 against 160.3 %).
constexpr double kFloorUnderCrestM = 0.0;
constexpr double kMinBoxHeightM = 0.02;  // the floor stays this far under the box's top (m)

struct FramePoint {
  Eigen::Vector3d f;    // frame coordinates
  std::size_t index;    // cloud index
};

struct RidgeGeom {
  std::vector<Eigen::Vector3d> pts;  // polyline (frame), extended at the ends when `reach`
  std::vector<double> s;             // arc length at each vertex (start of the original at 0)
  Eigen::Vector2d lo = Eigen::Vector2d::Zero(), hi = Eigen::Vector2d::Zero();  // plan box of the polyline
  // Plan distance from p to the box: no point of the polyline is nearer.
  double box_distance(const Eigen::Vector3d& p) const {
    return (p.head<2>() - p.head<2>().cwiseMax(lo).cwiseMin(hi)).norm();
  }
};

RidgeGeom ridge_geom(const RidgeLine& r, double reach) {
  RidgeGeom g;
  g.pts = r.points;
  if (reach > 0 && g.pts.size() >= 2) {
    const Eigen::Vector3d d0 = (g.pts[1] - g.pts[0]).normalized(), d1 = (g.pts.back() - g.pts[g.pts.size() - 2]).normalized();
    g.pts.insert(g.pts.begin(), g.pts.front() - reach * d0);
    g.pts.push_back(g.pts.back() + reach * d1);
  }
  double acc = reach > 0 ? -reach : 0.0;
  g.lo = g.hi = g.pts.front().head<2>();
  for (const auto& q : g.pts) g.lo = g.lo.cwiseMin(q.head<2>()), g.hi = g.hi.cwiseMax(q.head<2>());
  for (std::size_t i = 0; i < g.pts.size(); ++i) {
    if (i) acc += (g.pts[i] - g.pts[i - 1]).norm();
    g.s.push_back(acc);
  }
  return g;
}

struct Proj {
  double s = 0, d = std::numeric_limits<double>::infinity(), zc = 0;
  double side = 1;  // +1 when the point lies left of the ridge's direction, −1 right
};

// Plan projection onto the polyline: arc length, plan distance, crest height there.
Proj project(const RidgeGeom& g, const Eigen::Vector3d& p) {
  Proj best;
  for (std::size_t i = 1; i < g.pts.size(); ++i) {
    const Eigen::Vector2d a = g.pts[i - 1].head<2>(), b = g.pts[i].head<2>(), q = p.head<2>();
    const Eigen::Vector2d ab = b - a;
    const double t = std::clamp((q - a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
    const double d = (a + t * ab - q).norm();
    const double cross = ab.x() * (q - a).y() - ab.y() * (q - a).x();
    if (d < best.d)
      best = {g.s[i - 1] + t * (g.s[i] - g.s[i - 1]), d, g.pts[i - 1].z() + t * (g.pts[i].z() - g.pts[i - 1].z()), cross < 0 ? -1.0 : 1.0};
  }
  return best;
}

struct CorridorPoint {
  double s, h, d, o;  // along the ridge; height over the slope junction; plan distance; signed (+ left of the ridge)
  std::size_t fp;     // index into the frame points
  double zc = 0;      // frame z of the slope junction under it
};

struct Crest {
  double a = 0, b = 0;  // crest height over the junction: a + b s
  double at(double s) const { return a + b * s; }
};

// The two highest heights of a set of points (−inf where fewer).
struct Top2 {
  double a = -INFINITY, b = -INFINITY;
  void add(double h) {
    if (h > a) b = a, a = h;
    else if (h > b) b = h;
  }
};

// The corridor's crest-height points (kCrestMinM..kCrestMaxM over the junction) binned by
// stretch (kCrestStretchM along the ridge) and plan offset (kCrestOffsetStepM across): each
// bin's two highest, so a band of bins gives its stretch top without another pass.
struct CrestBins {
  int lateral_bins = 0;
  std::map<int, std::vector<Top2>> by_stretch;  // stretch → per offset bin

  CrestBins(const std::vector<CorridorPoint>& cp, double corridor)
      : lateral_bins(int(std::ceil(2 * corridor / kCrestOffsetStepM))) {
    for (const auto& c : cp) {
      if (c.h <= kCrestMinM || c.h >= kCrestMaxM) continue;
      const int lb = std::clamp(int(std::floor((c.o + corridor) / kCrestOffsetStepM)), 0, lateral_bins - 1);
      auto [it, fresh] = by_stretch.try_emplace(int(std::floor(c.s / kCrestStretchM)), std::size_t(lateral_bins));
      it->second[std::size_t(lb)].add(c.h);
    }
  }
  // Per stretch: the second highest point in offset bins [lo, hi) (one stray return does not
  // lift it); stretches with fewer than two points there are left out.
  std::map<int, double> tops(int lo, int hi) const {
    std::map<int, double> out;
    for (const auto& [k, bins] : by_stretch) {
      Top2 t;
      for (int b = std::max(lo, 0); b < std::min(hi, lateral_bins); ++b) t.add(bins[std::size_t(b)].a), t.add(bins[std::size_t(b)].b);
      if (std::isfinite(t.b)) out[k] = t.b;
    }
    return out;
  }
};

double median_of(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Where across the corridor the ridge solid stands: the band of offset bins (kCrestLateralM
// either side) whose typical stretch top (the median over stretches: the components stand on
// fewer than half of them) is highest. The fitted slopes' junction can miss the solid by a few
// decimetres (a gable ridge sits on the verge, not on the fitted edge). Returns the band's first bin.
int crest_band(const CrestBins& bins, int band) {
  int best_lo = (bins.lateral_bins - band) / 2;
  double best = -INFINITY;
  const std::size_t stretches = bins.tops(0, bins.lateral_bins).size();
  for (int lo = 0; lo + band <= bins.lateral_bins; ++lo) {
    std::vector<double> tops;
    for (const auto& [k, t] : bins.tops(lo, lo + band)) tops.push_back(t);
    if (tops.size() * 2 < stretches) continue;  // a band seen on fewer than half the stretches
    const double m = median_of(tops);
    if (m > best + kCrestBinM) best = m, best_lo = lo;
  }
  return best_lo;
}

// The crest line through the stretch tops within kCrestWindowM of `guide`; the guide's height
// where fewer than kCrestMinPoints are.
Crest crest_near(const std::map<int, double>& tops, const Crest& guide) {
  std::vector<Eigen::Vector2d> near;
  for (const auto& [k, t] : tops) {
    const double s = (k + 0.5) * kCrestStretchM;
    if (std::abs(t - guide.at(s)) < kCrestWindowM) near.emplace_back(s, t);
  }
  if (near.size() < kCrestMinPoints) return guide;
  const RobustLine line = robust_line(near, kCrestHuberM, kCrestRounds);
  return line.ok ? Crest{line.a, line.b} : guide;
}

// How many stretch tops lie within kCrestWindowM of the crest.
std::size_t crest_support(const std::map<int, double>& tops, const Crest& c) {
  std::size_t n = 0;
  for (const auto& [k, t] : tops) n += std::abs(t - c.at((k + 0.5) * kCrestStretchM)) < kCrestWindowM;
  return n;
}

// The most common stretch top (kCrestBinM bins, each with its neighbours) once `slope` · s is
// taken off, over the tops within kCrestWindowM of `near` when one is given.
Crest common_crest(const std::map<int, double>& tops, double slope, const Crest* near) {
  std::map<int, int> hist;  // bins of t − slope · s → stretches
  for (const auto& [k, t] : tops) {
    const double s = (k + 0.5) * kCrestStretchM;
    if (!near || std::abs(t - near->at(s)) < kCrestWindowM) ++hist[int(std::floor((t - slope * s) / kCrestBinM))];
  }
  Crest crest{0, slope};
  int best = 0;
  for (const auto& [k, n] : hist) {
    const int smooth = n + (hist.count(k - 1) ? hist.at(k - 1) : 0) + (hist.count(k + 1) ? hist.at(k + 1) : 0);
    if (smooth > best) best = smooth, crest.a = (k + 0.5) * kCrestBinM;
  }
  return crest;
}

// The ridge solid's top over the slope junction, from the stretch tops near the solid's plan
// offset (stretch tops, not points: a densely scanned side face or one component must not
// outvote the crest seen along the whole ridge): the most common top, then a line through the
// tops near it (the fitted slopes need not run parallel to the solid's top). But the solid is the
// lowest surface seen all along — the components stand on it — and a dense row covering most of a
// short ridge makes its beasts' tops the most common: so the tops are also looked at under their
// kCrestLowShare quantile line, and when the most common top there, seen on kCrestMinShare of the
// stretches, lies a window (kCrestWindowM) or more under the overall one, that is the crest.
Crest fit_crest(const std::vector<CorridorPoint>& cp, double corridor) {
  const CrestBins bins(cp, corridor);
  const int band = int(std::lround(2 * kCrestLateralM / kCrestOffsetStepM));
  const int lo = crest_band(bins, band);
  log_debug("crest: solid at {:+.2f} m beside the ridge line", (lo + 0.5 * band) * kCrestOffsetStepM - corridor);
  const std::map<int, double> tops = bins.tops(lo, lo + band);
  const Crest common = crest_near(tops, common_crest(tops, 0.0, nullptr));
  std::vector<Eigen::Vector2d> st;
  for (const auto& [k, t] : tops) st.emplace_back((k + 0.5) * kCrestStretchM, t);
  const RobustLine low = quantile_line(st, kCrestLowShare, kCrestMaxSlope, kCrestSlopeStep, kCrestMinPoints);
  if (!low.ok) return common;
  const Crest low_line{low.a, low.b};
  const Crest under = crest_near(tops, common_crest(tops, low.b, &low_line));
  const std::size_t need = std::max(kCrestMinPoints, std::size_t(std::ceil(kCrestMinShare * double(tops.size()))));
  const double mid = 0.5 * (st.front().x() + st.back().x());
  return crest_support(tops, under) >= need && common.at(mid) - under.at(mid) >= kCrestWindowM ? under : common;
}

struct Bump {
  double s_lo = 0, s_hi = 0, height = 0;
  std::vector<std::size_t> fps;
  double floor = -std::numeric_limits<double>::infinity();  // frame z of the crest under its highest end
  double mid() const { return 0.5 * (s_lo + s_hi); }
};

std::vector<Bump> bumps_over(std::vector<CorridorPoint> cp, const Crest& crest, const ComponentFinderSettings& st) {
  std::vector<CorridorPoint> above;
  for (const auto& c : cp)
    if (c.h > crest.at(c.s) + st.above_crest_m) above.push_back(c);
  std::sort(above.begin(), above.end(), [](const auto& x, const auto& y) { return x.s != y.s ? x.s < y.s : x.fp < y.fp; });
  std::vector<Bump> out;
  std::vector<double> heights;  // of the current bump's points over the crest
  // Its height: the point kBumpTopShare down from its highest (a stray return or mixed pixel
  // over a small beast must not make it twice as tall as its neighbours).
  auto flush = [&](Bump& b) {
    const auto k = std::min(heights.size() - 1, std::size_t(kBumpTopShare * double(heights.size())));
    std::nth_element(heights.begin(), heights.begin() + std::ptrdiff_t(k), heights.end(), std::greater<>());
    b.height = heights[k];
    if (b.fps.size() >= st.min_points && b.height >= st.min_height_m) out.push_back(std::move(b));
    heights.clear();
  };
  Bump cur;
  for (const auto& c : above) {
    if (!cur.fps.empty() && c.s - cur.s_hi > st.gap_m) flush(cur), cur = Bump{};
    if (cur.fps.empty()) cur.s_lo = c.s;
    cur.s_hi = c.s;
    heights.push_back(c.h - crest.at(c.s));
    cur.fps.push_back(c.fp);
    cur.floor = std::max(cur.floor, c.zc + crest.at(c.s) - kFloorUnderCrestM);
  }
  if (!cur.fps.empty()) flush(cur);
  return out;
}

// How clearly a slot is filled: from kBaseConfidence with a handful of points to
// kBaseConfidence + kClarityGain with four times the minimum.
double slot_confidence(std::size_t points, const ComponentFinderSettings& st) {
  return kBaseConfidence + kClarityGain * std::min(1.0, double(points) / double(4 * st.min_points));
}

struct Finder {
  const RoofModel& m;
  const ComponentFinderSettings& st;
  std::vector<FramePoint> pts;
  std::vector<bool> claimed;
  ComponentSearch out;

  // A frame direction as a survey-frame plan heading (unit, horizontal).
  Eigen::Vector3d heading(const Eigen::Vector3d& frame_dir) const {
    Eigen::Vector3d d = m.to_survey(frame_dir) - m.to_survey(Eigen::Vector3d::Zero());
    d.z() = 0;
    return d.normalized();
  }
  // Down ridge r to its start (the outer end of a beast ridge).
  Eigen::Vector3d down_ridge(const RidgeLine& r) const { return heading(r.points.front() - r.points.back()); }

  // The points of `fps` with at least kStrayNeighbours others within kStrayLinkM (all of them when
  // that would leave too few).
  std::vector<std::size_t> without_strays(const std::vector<std::size_t>& fps) const {
    if (fps.size() <= kStrayNeighbours + 1) return fps;
    std::vector<Eigen::Vector3f> xyz;
    for (std::size_t k : fps) xyz.push_back(pts[k].f.cast<float>());
    const KdTree tree(xyz);
    std::vector<std::uint32_t> idx(kStrayNeighbours + 1);
    std::vector<float> sq(kStrayNeighbours + 1);
    std::vector<std::size_t> kept;
    for (std::size_t i = 0; i < xyz.size(); ++i)
      if (tree.knn_within(xyz[i], kStrayNeighbours + 1, float(kStrayLinkM), idx.data(), sq.data()) > kStrayNeighbours)
        kept.push_back(fps[i]);
    return kept.size() >= std::min<std::size_t>(fps.size(), st.min_points) ? kept : fps;
  }

  // The component's box: the frame box of its points and of `extra` frame points (where it stands
  // on the ridge or hangs from the eave: the parts the search cut off), as a survey box.
  FoundComponent make(Category c, Beast b, const char* pinyin, std::string slot, const std::vector<std::size_t>& fps,
                      double height, double conf, const std::vector<Eigen::Vector3d>& extra = {}) {
    return make(c, b, pinyin, std::move(slot), fps, height, conf, extra, std::nullopt);
  }
  // The same for a bump on a ridge: its box and crop start at its floor (a seat under it is not it).
  FoundComponent make(Category c, Beast b, std::string slot, const Bump& bump) {
    return make(c, b, "", std::move(slot), bump.fps, bump.height, slot_confidence(bump.fps.size(), st), {}, bump.floor);
  }
  FoundComponent make(Category c, Beast b, const char* pinyin, std::string slot, const std::vector<std::size_t>& fps,
                      double height, double conf, const std::vector<Eigen::Vector3d>& extra, std::optional<double> floor) {
    FoundComponent fc;
    fc.category = c;
    fc.beast = b;
    fc.label = slot_label(c, b, pinyin);
    fc.slot = std::move(slot);
    fc.points = fps.size();
    fc.height_m = height;
    fc.confidence = std::clamp(conf, 0.0, 1.0);
    Eigen::Vector3d flo = Eigen::Vector3d::Constant(1e300), fhi = -flo;
    for (std::size_t k : without_strays(fps)) {
      flo = flo.cwiseMin(pts[k].f);
      fhi = fhi.cwiseMax(pts[k].f);
    }
    for (std::size_t k : fps) claimed[k] = true;
    for (const auto& e : extra) flo = flo.cwiseMin(e), fhi = fhi.cwiseMax(e);
    fc.lo = Eigen::Vector3d::Constant(1e300);
    fc.hi = -fc.lo;
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector3d w = m.to_survey(Eigen::Vector3d((i & 1) ? fhi.x() : flo.x(), (i & 2) ? fhi.y() : flo.y(), (i & 4) ? fhi.z() : flo.z()));
      fc.lo = fc.lo.cwiseMin(w);
      fc.hi = fc.hi.cwiseMax(w);
    }
    if (floor) {
      fc.floor_z = std::min(m.to_survey(Eigen::Vector3d(flo.x(), flo.y(), *floor)).z(), fc.hi.z() - kMinBoxHeightM);
      fc.lo.z() = std::max(fc.lo.z(), *fc.floor_z);
    }
    return fc;
  }
};

std::string sign_name(double x) { return x < 0 ? "−" : "+"; }

// Whether the innermost bump is a chui shou: a row's other bumps are its beasts, and the chui
// shou stands taller (kChuiOverRow of their median height) or longer (kChuiLongerThanRow of their
// median length) than they do. With fewer than kChuiRowToCompare beasts it is taken as one.
bool stands_out_of_row(const std::vector<Bump>& b) {
  if (b.size() < kChuiRowToCompare + 1) return true;
  std::vector<double> h, len;
  for (std::size_t i = 0; i + 1 < b.size(); ++i) h.push_back(b[i].height), len.push_back(b[i].s_hi - b[i].s_lo);
  const Bump& c = b.back();
  return c.height >= kChuiOverRow * median_of(h) || c.s_hi - c.s_lo >= kChuiLongerThanRow * median_of(len);
}

// Row rule on one beast ridge: bumps from the outer end, the innermost the chui shou (when it
// stands out of the row), the rest the immortal and the zou shou in order on an even pitch (a long
// gap leaves slots empty).
void assign_row(Finder& F, int ri, const RidgeLine& r, const std::vector<Bump>& bumps, double crest_h) {
  RidgeRow row;
  row.ridge = ri;
  row.kind = r.kind;
  row.crest_height_m = crest_h;
  row.bumps = int(bumps.size());
  std::vector<Bump> b = bumps;
  const std::string name = fmt::format("{} ridge {}", to_string(r.kind), ri);
  if (b.empty()) {
    F.out.rows.push_back(row);
    return;
  }
  // The chui shou: the innermost bump standing as high as the row's lower half.
  std::vector<double> hs;
  for (const auto& x : b) hs.push_back(x.height);
  std::sort(hs.begin(), hs.end());
  const double median_h = hs[hs.size() / 2];
  while (b.size() > 1 && b.back().height < kChuiClearRatio * median_h) {
    row.anomalies.push_back(fmt::format("{}: a low bump at {:.2f} m behind the row is no chui shou", name, b.back().mid()));
    b.pop_back();
  }
  if (stands_out_of_row(b)) {
    const Bump chui = b.back();
    b.pop_back();
    F.out.components.push_back(F.make(Category::chui_shou, Beast::none, name + " chui shou", chui));
    F.out.components.back().ridge = ri;
    F.out.components.back().facing = F.down_ridge(r);
  } else {
    row.anomalies.push_back(fmt::format("{}: no chui shou seen behind the row (its innermost bump at {:.2f} m is the size of "
                                        "its beasts)", name, b.back().mid()));
  }
  // Extra bumps: much lower than the row's median.
  std::vector<Bump> row_b;
  std::vector<double> rh;
  for (const auto& x : b) rh.push_back(x.height);
  std::sort(rh.begin(), rh.end());
  for (const auto& x : b) {
    if (!rh.empty() && x.height < F.st.extra_height_ratio * rh[rh.size() / 2]) {
      row.anomalies.push_back(fmt::format("{}: a low extra bump at {:.2f} m is no slot of the row", name, x.mid()));
      continue;
    }
    row_b.push_back(x);
  }
  if (row_b.empty()) {
    row.anomalies.push_back(fmt::format("{}: a chui shou but no row in front of it", name));
    F.out.rows.push_back(row);
    return;
  }
  // Slots on the pitch: gaps between consecutive bumps; a long one leaves slots empty.
  std::vector<double> pitches;
  for (std::size_t i = 1; i < row_b.size(); ++i) pitches.push_back(row_b[i].mid() - row_b[i - 1].mid());
  std::vector<double> sp = pitches;
  std::sort(sp.begin(), sp.end());
  const double pitch = sp.empty() ? 0.0 : sp[(sp.size() - 1) / 2];  // lower median: a row of three with one gap
  int slot = 0;
  for (std::size_t i = 0; i < row_b.size(); ++i) {
    if (i > 0) {
      const double gap = pitches[i - 1];
      const int steps = pitch > 0 && gap > F.st.missing_gap_ratio * pitch ? int(std::lround(gap / pitch)) : 1;
      for (int e = 1; e < steps; ++e) row.empty_slots.push_back(slot + e);
      slot += steps;
    }
    if (slot >= int(ridge_row_order().size())) {
      row.anomalies.push_back(fmt::format("{}: more bumps than the row has beasts", name));
      break;
    }
    const Beast beast = ridge_row_order()[std::size_t(slot)].beast;
    FoundComponent fc = F.make(Category::zou_shou, beast, fmt::format("{} slot {}", name, slot), row_b[i]);
    fc.ridge = ri;
    fc.slot_index = slot;
    fc.facing = F.down_ridge(r);
    F.out.components.push_back(std::move(fc));
  }
  if (!row.empty_slots.empty())
    row.anomalies.push_back(fmt::format("{}: {} empty slot(s) in the row", name, row.empty_slots.size()));
  row.slots = slot + 1;
  row.grade = slot;
  F.out.rows.push_back(row);
}

void search_ridges(Finder& F) {
  const std::vector<RidgeLine> ridges = ridge_lines(F.m);
  std::vector<RidgeGeom> geoms;
  for (const auto& r : ridges) geoms.push_back(ridge_geom(r, r.kind == RidgeKind::main ? F.st.end_reach_m : 0.0));
  std::vector<std::vector<CorridorPoint>> corridor(ridges.size());
  for (std::size_t k = 0; k < F.pts.size(); ++k) {
    int best = -1;
    Proj bp;
    for (std::size_t ri = 0; ri < geoms.size(); ++ri) {
      // A ridge whose box lies beyond the corridor cannot take the point: the nearest ridge
      // found among the others is the nearest of all whenever the point is in a corridor.
      if (geoms[ri].box_distance(F.pts[k].f) >= F.st.corridor_m) continue;
      const Proj p = project(geoms[ri], F.pts[k].f);
      if (p.d < bp.d) bp = p, best = int(ri);
    }
    if (best < 0 || bp.d >= F.st.corridor_m || F.claimed[k]) continue;
    const RidgeLine& r = ridges[std::size_t(best)];
    const double h = F.pts[k].f.z() - bp.zc;
    // Where a ridge joins a taller one (its inner end) the solids merge: no component there.
    const bool under_crown = r.kind == RidgeKind::hip || r.kind == RidgeKind::gable;
    if (r.kind != RidgeKind::main && bp.s > r.length() - (under_crown ? F.st.crown_clear_m : F.st.junction_clear_m)) continue;
    if (h > (r.kind == RidgeKind::main ? F.st.max_main_height_m : F.st.max_height_m)) continue;
    corridor[std::size_t(best)].push_back({bp.s, h, bp.d, bp.side * bp.d, k, bp.zc});
  }
  std::vector<Crest> crests;
  for (std::size_t ri = 0; ri < ridges.size(); ++ri) {
    if (ridges[ri].kind != RidgeKind::main) {
      crests.push_back(fit_crest(corridor[ri], F.st.corridor_m));
      continue;
    }
    // The main ridge's crest from its middle: the wen shou may cover half of a short ridge.
    const double L = ridges[ri].length();
    std::vector<CorridorPoint> middle;
    for (const auto& c : corridor[ri])
      if (c.s > kMainCrestShare * L && c.s < (1 - kMainCrestShare) * L) middle.push_back(c);
    crests.push_back(fit_crest(middle.size() >= kCrestMinPoints ? middle : corridor[ri], F.st.corridor_m));
  }
  if (F.m.form == RoofForm::pyramid) {  // the finial over the apex, before the hips' upper ends
    double crest_h = 0;
    for (std::size_t ri = 0; ri < ridges.size(); ++ri) crest_h = std::max(crest_h, crests[ri].a);
    const double apex_z = F.m.eave_z + F.m.rise + crest_h + F.st.above_crest_m;
    std::vector<std::size_t> fps;
    for (std::size_t k = 0; k < F.pts.size(); ++k)
      if (F.pts[k].f.head<2>().norm() < kApexRadiusM && F.pts[k].f.z() > apex_z) fps.push_back(k);
    if (fps.size() >= F.st.min_points)
      F.out.components.push_back(F.make(Category::other, Beast::none, "baoding", "apex", fps, 0, slot_confidence(fps.size(), F.st)));
  }
  for (std::size_t ri = 0; ri < ridges.size(); ++ri)
    log_debug("{} ridge {}: crest {:.3f} m + {:.4f} s over the slopes' junction", to_string(ridges[ri].kind), ri, crests[ri].a,
              crests[ri].b);
  for (std::size_t ri = 0; ri < ridges.size(); ++ri) {
    std::vector<CorridorPoint> free;
    for (const auto& c : corridor[ri])
      if (!F.claimed[c.fp]) free.push_back(c);
    const std::vector<Bump> bumps = bumps_over(free, crests[ri], F.st);
    const RidgeLine& r = ridges[ri];
    for (const auto& bu : bumps)
      log_debug("{} ridge {}: bump {:.2f}..{:.2f} m, {:.2f} m high, {} points", to_string(r.kind), ri, bu.s_lo, bu.s_hi, bu.height,
                bu.fps.size());
    if (r.kind == RidgeKind::main) {
      // Wen shou: the largest bump at each end, within a quarter of the ridge.
      const double L = r.length();
      for (int end = 0; end < 2; ++end) {
        const Bump* pick = nullptr;
        for (const auto& b : bumps) {
          const bool near = end == 0 ? b.mid() < kWenShouEndShare * L : b.mid() > (1 - kWenShouEndShare) * L;
          if (near && (!pick || b.fps.size() > pick->fps.size())) pick = &b;  // the largest: a tail may come apart
        }
        if (!pick) {
          F.out.anomalies.push_back(fmt::format("main ridge: no wen shou at the {}u end", end == 0 ? "−" : "+"));
          continue;
        }
        FoundComponent fc = F.make(Category::wen_shou, Beast::none, "", fmt::format("main ridge {}u end", end == 0 ? "−" : "+"),
                                   pick->fps, pick->height, slot_confidence(pick->fps.size(), F.st));  // the ridge runs into its mouth: no floor
        fc.ridge = int(ri);
        fc.facing = end == 0 ? F.down_ridge(r) : Eigen::Vector3d(-F.down_ridge(r));  // its tail out of the ridge end
        F.out.components.push_back(std::move(fc));
      }
    } else if (r.carries_row) {
      assign_row(F, int(ri), r, bumps, crests[ri].a);
    } else if (bumps.empty()) {  // said, never silent: the truth of a gable-and-hip has one here
      F.out.anomalies.push_back(fmt::format("gable ridge {}: no chui shou (nothing rises above its crest, {:.2f} m)", ri, crests[ri].a));
    } else {  // gable ridge of a gable-and-hip: the chui shou at its foot
      FoundComponent fc = F.make(Category::chui_shou, Beast::none, fmt::format("gable ridge {} chui shou", ri), bumps.front());
      fc.ridge = int(ri);
      fc.facing = F.down_ridge(r);
      F.out.components.push_back(std::move(fc));
    }
  }
}

// Off-roof points: below the eave or with no roof over them.
bool off_roof(const Finder& F, const Eigen::Vector3d& f) {
  const double h = F.m.height(f.x(), f.y());
  return !std::isfinite(h) || std::abs(f.z() - h) > F.st.off_roof_m;
}

void search_corners(Finder& F) {
  for (const EaveCorner& c : eave_corners(F.m)) {
    const Eigen::Vector2d out = c.outward.head<2>(), side(-out.y(), out.x());
    std::vector<std::size_t> fps;
    for (std::size_t k = 0; k < F.pts.size(); ++k) {
      const Eigen::Vector3d& f = F.pts[k].f;
      const Eigen::Vector2d d = f.head<2>() - c.p.head<2>();
      const double t = d.dot(out), l = d.dot(side);
      if (F.claimed[k] || t < kCornerClearM || t > F.st.corner_reach_m || std::abs(l) > kCornerHalfWidthM) continue;
      if (f.z() > c.p.z() + kCornerRiseM || f.z() < c.p.z() - kCornerDropM || !off_roof(F, f)) continue;
      fps.push_back(k);
    }
    if (fps.size() < F.st.min_points) {
      F.out.anomalies.push_back(fmt::format("{}eave corner ({}u {}v): no tao shou", c.lower ? "lower " : "", sign_name(c.p.x()),
                                            sign_name(c.p.y())));
      continue;
    }
    F.out.components.push_back(F.make(Category::tao_shou, Beast::none, "",
                                      fmt::format("{}eave corner {}u {}v", c.lower ? "lower " : "", sign_name(c.p.x()), sign_name(c.p.y())),
                                      fps, 0, slot_confidence(fps.size(), F.st), {c.p}));  // it hangs from the corner
    F.out.components.back().facing = F.heading(c.outward);
  }
}

// Tile ends along every eave side: clusters of the points hanging below the eave line outside it
// (the eave's own edge stands just outside the fitted line at eave height), each then taking every
// off-roof point of its stretch of the eave, up to a little over the eave line.
void search_eaves(Finder& F) {
  int side_index = 0;
  for (const EaveSide& e : eave_sides(F.m)) {
    const Eigen::Vector2d a = e.a.head<2>(), along = (e.b - e.a).head<2>().normalized(), out = e.outward.head<2>();
    const double len = (e.b - e.a).head<2>().norm();
    struct Near {
      double t, w;
      std::size_t k;
      bool below;
    };
    std::vector<Near> near;
    for (std::size_t k = 0; k < F.pts.size(); ++k) {
      const Eigen::Vector3d& f = F.pts[k].f;
      const Eigen::Vector2d d = f.head<2>() - a;
      const double t = d.dot(along), w = d.dot(out);
      if (F.claimed[k] || w < -kTileEndInsideM || w > F.st.eave_reach_m || t < F.st.corner_clear_m || t > len - F.st.corner_clear_m) continue;
      if (f.z() > e.a.z() + kTileEndRiseM || f.z() < e.a.z() - kTileEndDropMaxM || !off_roof(F, f)) continue;
      // Its hanging part: out of the eave line and under it, or (seen from above, its face
      // hidden) reaching past the eave further than the eave's own edge does.
      near.push_back({t, w, k, (w >= kTileEndOutM && f.z() < e.a.z() - F.st.tile_end_drop_m) || w >= F.st.tile_end_reach_m});
    }
    std::sort(near.begin(), near.end(), [](const Near& x, const Near& y) { return x.t != y.t ? x.t < y.t : x.k < y.k; });
    int found = 0;
    auto take = [&](double t0, double t1, double out_most, std::size_t below) {
      if (below < F.st.min_points || out_most < F.st.tile_end_reach_m) return;
      std::vector<std::size_t> fps;
      for (const Near& n : near)
        if (n.t >= t0 - kTileEndInsideM && n.t <= t1 + kTileEndInsideM) fps.push_back(n.k);
      F.out.components.push_back(F.make(Category::other, Beast::none, "goutou",
                                        fmt::format("{}eave side {} tile end {}", e.lower ? "lower " : "", side_index, found++), fps, 0,
                                        slot_confidence(below, F.st)));
      F.out.components.back().facing = F.heading(e.outward);
    };
    double t0 = 0, last = -1e300, out_most = 0;
    std::size_t below = 0;
    for (const Near& n : near) {
      if (!n.below) continue;
      if (below > 0 && n.t - last > 2 * F.st.gap_m) take(t0, last, out_most, below), below = 0, out_most = 0;
      if (below == 0) t0 = n.t;
      ++below;
      last = n.t;
      out_most = std::max(out_most, n.w);
    }
    if (below > 0) take(t0, last, out_most, below);
    ++side_index;
  }
}

void grade_from_rows(ComponentSearch& out) {
  std::map<int, int> votes;  // upper rows only: the lower eave's rows are kept apart
  std::vector<std::string> listed;
  for (const auto& r : out.rows) {
    if (r.grade < 0 || r.kind == RidgeKind::lower_corner) continue;
    ++votes[r.grade];
    listed.push_back(fmt::format("ridge {}: {}", r.ridge, r.grade));
    for (const auto& a : r.anomalies) out.anomalies.push_back(a);
  }
  if (votes.empty()) return;
  int best = -1, count = 0;
  for (const auto& [g, n] : votes)
    if (n > count) best = g, count = n;
  out.grade = best;
  if (votes.size() > 1) out.anomalies.push_back(fmt::format("the rows disagree on the grade ({}); {} taken", fmt::join(listed, ", "), best));
  if (best > 10) out.anomalies.push_back(fmt::format("grade {} is more than the row has beasts", best));
  else if (best % 2 == 0 && best != 10) out.anomalies.push_back(fmt::format("grade {} is even (the rule wants an odd count)", best));
}

}  // namespace

std::string slot_label(Category c, Beast b, const char* other_pinyin) {
  if (c == Category::other) return other_pinyin;
  for (const auto& dc : detector_classes())
    if (dc.category == c && dc.beast == b) return dc.label;
  return "";
}

ComponentSearch find_components(const Cloud& cloud, const RoofModel& m, const ComponentFinderSettings& st) {
  Finder F{m, st, {}, {}, {}};
  const double X = std::max(m.half_length, m.lower_half_length) + kFrameMarginM,
               Y = std::max(m.half_depth, m.lower_half_depth) + kFrameMarginM;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d f = m.to_frame(cloud.point(i));
    if (std::abs(f.x()) <= X && std::abs(f.y()) <= Y) F.pts.push_back({f, i});
  }
  F.claimed.assign(F.pts.size(), false);
  search_corners(F);  // first: an upper corner's tao shou hangs over the lower skirt's corner ridge
  search_ridges(F);
  search_eaves(F);
  grade_from_rows(F.out);
  return std::move(F.out);
}

}  // namespace jishou
