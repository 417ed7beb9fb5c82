#include "scheduler/ridge_infill.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "library/median.hpp"
#include "scheduler/point_clusters.hpp"

namespace jishou {

namespace {
// A row whose fitted spacing is at most this (m) is no row of beasts (coincident detections).
constexpr double kMinRowSpacingM = 0.05;
// A row running steeper than this horizontal length per step (m) has no facing of its own.
constexpr double kMinPlanStepM = 1e-6;

using Eigen::Vector3d;

// Row position (0 = the immortal) of the detection's most confident type, or -1 when that type is
// not a zou shou.
int row_position(const Detection& d, const Library& lib) {
  std::string code = d.code, label = d.label;
  double best = d.confidence;
  for (const auto& a : d.alternatives)
    if (a.confidence > best) best = a.confidence, code = a.code, label = a.label;
  Beast beast = Beast::none;
  if (!code.empty()) {
    const Entry* e = lib.find(code);
    if (!e || e->category != Category::zou_shou) return -1;
    beast = e->beast;
  } else {
    for (const auto& c : detector_classes())
      if (label == c.label && c.category == Category::zou_shou) beast = c.beast;
  }
  const auto row = ridge_row_order();
  for (std::size_t k = 0; k < row.size(); ++k)
    if (row[k].beast == beast) return int(k);
  return -1;
}

struct Member {
  std::size_t det;  // index in detections
  int k;            // row position
  Vector3d centre, half;
  std::optional<double> floor_under;  // how far its region's floor lies under its centre (m)
};

}  // namespace

std::vector<Detection> ridge_infill(const std::vector<Detection>& detections, const BuildingInput& building,
                                    const Library& lib, const RidgeInfillSettings& s,
                                    std::vector<std::pair<std::size_t, Eigen::Vector3d>>* facings) {
  std::vector<Detection> out;
  if (!s.enabled || building.grade <= 0) return out;
  const auto row_order = ridge_row_order();
  const int last = std::min(building.grade, int(row_order.size()) - 1);
  std::vector<Vector3d> centres;
  std::vector<Member> zs;
  for (std::size_t i = 0; i < detections.size(); ++i) {
    const auto [lo, hi] = detections[i].region.bounds(0);
    centres.push_back(0.5 * (lo + hi));
    const int k = row_position(detections[i], lib);
    const std::optional<double>& floor = detections[i].region.floor_z;
    const Vector3d c = 0.5 * (lo + hi);
    if (k >= 0 && k <= last)
      zs.push_back({i, k, c, 0.5 * (hi - lo), floor ? std::optional<double>(c.z() - *floor) : std::nullopt});
  }
  if (int(zs.size()) < s.min_members) return out;
  // Rows: single-linkage clusters at link_factor × the median nearest-neighbour distance.
  std::vector<Vector3d> at;
  for (const auto& z : zs) at.push_back(z.centre);
  const double link = s.link_factor * median_neighbour_distance(at);
  int rows = 0;
  const std::vector<int> row_of = link_clusters(at, link, &rows);
  for (int r = 0; r < rows; ++r) {
    std::vector<const Member*> m;
    for (std::size_t i = 0; i < zs.size(); ++i)
      if (row_of[i] == r) m.push_back(&zs[i]);
    if (int(m.size()) < s.min_members) continue;
    // Robust line P(k) = A + k·S: S the per-axis median of pairwise slopes, A the median intercept.
    std::vector<double> sx, sy, sz;
    for (std::size_t i = 0; i < m.size(); ++i)
      for (std::size_t j = i + 1; j < m.size(); ++j) {
        if (m[i]->k == m[j]->k) continue;
        const Vector3d d = (m[j]->centre - m[i]->centre) / double(m[j]->k - m[i]->k);
        sx.push_back(d.x()), sy.push_back(d.y()), sz.push_back(d.z());
      }
    if (sx.empty()) continue;
    const Vector3d S(median(sx), median(sy), median(sz));
    std::vector<double> ax, ay, az;
    for (const Member* p : m) {
      const Vector3d a = p->centre - double(p->k) * S;
      ax.push_back(a.x()), ay.push_back(a.y()), az.push_back(a.z());
    }
    const Vector3d A(median(ax), median(ay), median(az));
    const double spacing = S.norm();
    if (!(spacing > kMinRowSpacingM) || spacing > link) continue;
    std::size_t inliers = 0;
    for (const Member* p : m) inliers += (p->centre - (A + double(p->k) * S)).norm() <= s.max_residual * spacing;
    if (double(inliers) < s.min_inlier_fraction * double(m.size())) continue;
    const Vector3d down(-S.x(), -S.y(), 0);  // towards the immortal: the way the row's beasts face
    const std::optional<Vector3d> facing = down.norm() > kMinPlanStepM ? std::optional<Vector3d>(down.normalized()) : std::nullopt;
    if (facings && facing)
      for (const Member* p : m)
        if ((p->centre - (A + double(p->k) * S)).norm() <= s.max_residual * spacing) facings->push_back({p->det, *facing});
    std::vector<double> hx, hy, hz;
    for (const Member* p : m) hx.push_back(p->half.x()), hy.push_back(p->half.y()), hz.push_back(p->half.z());
    const Vector3d half(median(hx), median(hy), median(hz));
    // A floor where every member has one: as far under the slot as the members' lie under them.
    std::vector<double> under;
    for (const Member* p : m)
      if (p->floor_under) under.push_back(*p->floor_under);
    const bool floored = !under.empty() && under.size() == m.size();
    const double floor_under = floored ? median(under) : 0.0;
    for (int k = 0; k <= last; ++k) {
      const Vector3d q = A + double(k) * S;
      bool taken = false;
      for (const auto& c : centres) taken = taken || (c - q).norm() < s.occupied * spacing;
      for (const auto& d : out) taken = taken || (0.5 * (d.region.lo + d.region.hi) - q).norm() < s.occupied * spacing;
      if (taken) continue;
      std::string label;
      for (const auto& c : detector_classes())
        if (c.category == Category::zou_shou && c.beast == row_order[std::size_t(k)].beast) label = c.label;
      if (label.empty()) continue;
      Detection d;
      d.id = fmt::format("ridge{}-{}", r, k);
      d.label = label;
      d.confidence = s.confidence;
      d.region.is_box = true;
      d.region.lo = q - half;
      d.region.hi = q + half;
      if (floored) d.region.floor_z = q.z() - floor_under;
      d.facing = facing;
      out.push_back(d);
    }
  }
  return out;
}

}  // namespace jishou
