// The virtual survey of a synthetic building (see survey.hpp).
#include "synth/survey.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "engine/embree_scene.hpp"
#include "library/error.hpp"
#include "library/random.hpp"

namespace jishou::synth_detail {
using Eigen::Vector3d;

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kGroundMargin = 4.0;    // the flight covers this much ground around the building (m)
constexpr double kStationHeight = 1.6;   // scanner height over the ground (m)
constexpr double kStationDistance = 8.0; // stations stand 8–12 m off the building's corners (m)
constexpr double kStrayReach = 1.2;      // stray returns land up to this far along their ray (m)

struct RayBatch {
  std::vector<Ray> rays;
  std::vector<int> station;  // -1: the flight (or the close views), k: ground station k
  void add(const Vector3d& from, const Vector3d& dir, int st) {
    Ray r;
    r.origin = from.cast<float>();
    r.direction = dir.cast<float>();
    r.tnear = 0.1f;
    rays.push_back(r);
    station.push_back(st);
  }
};

// Flight lines along axis `along` (0: x, 1: y) over the building and its margin; each line's
// scanner sweeps across the track. Targets on a level plane at mid height, `ps` apart.
void flight_lines(RayBatch& out, const SiteBox& site, const SurveySettings& st, int along, double ps, CounterRng& rng) {
  const int across = 1 - along;
  const double zref = 0.5 * site.hi.z(), h = st.flight_height - zref;
  const double reach = h * std::tan(st.scan_half_angle), gap = 2 * reach * (1 - st.line_overlap);
  const double a0 = site.lo(along) - kGroundMargin, a1 = site.hi(along) + kGroundMargin;
  const double c0 = site.lo(across) - kGroundMargin, c1 = site.hi(across) + kGroundMargin;
  const double cy = std::cos(site.yaw), sy = std::sin(site.yaw);
  auto kept = [&](const Vector3d& t) {  // inside the building's footprint and margin
    const double u = cy * t.x() + sy * t.y(), v = -sy * t.x() + cy * t.y();
    return std::abs(u) <= site.half.x() + kGroundMargin && std::abs(v) <= site.half.y() + kGroundMargin;
  };
  // Lines on the survey's own grid (multiples of the gap), not centred on the building.
  for (double line = std::floor((c0 - reach) / gap) * gap; line <= c1 + reach; line += gap) {
    const double lo = std::max(c0, line - reach), hi = std::min(c1, line + reach);
    if (hi <= lo) continue;
    for (double a = a0; a < a1; a += ps)
      for (double c = lo; c < hi; c += ps) {
        Vector3d target, eye;
        target(along) = a + ps * rng.uniform();
        target(across) = c + ps * rng.uniform();
        target.z() = zref;
        if (!kept(target)) continue;
        eye(along) = target(along);
        eye(across) = line;
        eye.z() = st.flight_height;
        out.add(eye, target - eye, -1);
      }
  }
}

// A terrestrial station off each corner of the building, sweeping the building's azimuths and the
// elevations from below the lowest eave to over the top.
void ground_stations(RayBatch& out, const SiteBox& site, const SurveySettings& st, CounterRng& rng) {
  const Vector3d mid = 0.5 * (site.lo + site.hi);
  for (int k = 0; k < st.ground_stations; ++k) {
    const int sx = (k & 1) ? 1 : -1, sy = (k & 2) ? 1 : -1;
    const Vector3d corner(sx > 0 ? site.hi.x() : site.lo.x(), sy > 0 ? site.hi.y() : site.lo.y(), 0);
    const Vector3d diag = Vector3d(corner.x() - mid.x(), corner.y() - mid.y(), 0).normalized();
    const Vector3d eye = corner + diag * (kStationDistance + 4 * rng.uniform()) + Vector3d(0, 0, kStationHeight);
    double az_lo = 1e9, az_hi = -1e9, d_near = 1e9, d_far = 0;
    const double az_c = std::atan2(-diag.y(), -diag.x());
    for (int i = 0; i < 4; ++i) {
      const Vector3d c((i & 1) ? site.hi.x() : site.lo.x(), (i & 2) ? site.hi.y() : site.lo.y(), 0);
      const Vector3d v = c - eye;
      double az = std::atan2(v.y(), v.x()) - az_c;
      az = std::remainder(az, 2 * kPi);
      az_lo = std::min(az_lo, az), az_hi = std::max(az_hi, az);
      const double d = v.head<2>().norm();
      d_near = std::min(d_near, d), d_far = std::max(d_far, d);
    }
    const double el_lo = std::atan2(site.eave_low - 3.0 - kStationHeight, d_far);
    const double el_hi = std::atan2(site.hi.z() + 1.0 - kStationHeight, d_near);
    const double step = st.station_step;
    for (double el = el_lo; el < el_hi; el += step)
      for (double az = az_lo; az < az_hi; az += step / std::max(0.2, std::cos(el))) {
        const double e = el + step * rng.uniform(), a = az_c + az + step * rng.uniform();
        out.add(eye, Vector3d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e)), k);
      }
  }
}

// The close survey: rays from `eye` over a disc of `radius` around `target`, `spacing` apart there.
void view(RayBatch& out, const Vector3d& eye, const Vector3d& target, double radius, double spacing, CounterRng& vr) {
  const Vector3d f = target - eye;
  Vector3d u = f.cross(Vector3d::UnitZ());
  if (u.norm() < 1e-6) u = Vector3d::UnitX();
  u.normalize();
  const Vector3d v = u.cross(f.normalized());
  const int g = std::max(2, int(std::ceil(2 * radius / spacing)));
  for (int i = 0; i < g; ++i)
    for (int j = 0; j < g; ++j) {
      const double a = -radius + (i + vr.uniform()) * 2 * radius / g, b = -radius + (j + vr.uniform()) * 2 * radius / g;
      if (a * a + b * b > radius * radius) continue;
      out.add(eye, f + a * u + b * v, -1);
    }
}

void close_survey(RayBatch& out, const SiteBox& site, std::span<const CloseTarget> targets, const SurveySettings& st,
                  CounterRng& rng) {
  const Vector3d ext(std::max(-site.lo.x(), site.hi.x()), std::max(-site.lo.y(), site.hi.y()), site.hi.z());
  const double radius_all = ext.head<2>().norm() + 1.0;
  for (int k = 0; k < 4; ++k) {  // overview flight: four oblique passes
    const double az = kPi / 4 + k * kPi / 2;
    view(out, Vector3d(1.2 * ext.x() * std::cos(az), 1.2 * ext.y() * std::sin(az), ext.z() + 22), Vector3d(0, 0, 0.7 * ext.z()),
         radius_all, 0.16, rng);
  }
  for (int k = 0; k < 4; ++k) {  // ground views
    const double az = k * kPi / 2;
    const Vector3d gd(std::cos(az), std::sin(az), 0);
    view(out, Vector3d(gd.x() * (ext.x() + 18), gd.y() * (ext.y() + 18), 1.6), Vector3d(0, 0, 0.6 * ext.z()), radius_all * 0.8,
         0.22, rng);
  }
  // Three close views of every target: flight lines across a ridge, passes outside an eave.
  for (const CloseTarget& t : targets) {
    const double spacing = std::clamp(t.size * st.close_spacing, 0.006, 0.04), radius = 0.6 * t.size + 0.15;
    const double az0 = std::atan2(t.outward.y(), t.outward.x());
    const double azs[3] = {t.eave ? az0 - 1.0 : az0 + kPi / 2, t.eave ? az0 + 1.0 : az0 - kPi / 2, t.eave ? az0 : az0 + kPi / 2 + 0.6};
    const double els[3] = {t.eave ? 0.25 : 0.6, t.eave ? -0.2 : 0.6, t.eave ? 0.05 : 1.1};
    for (int k = 0; k < 3; ++k) {
      const double dist = 4.0 + 3.0 * rng.uniform();
      const Vector3d vd(std::cos(els[k]) * std::cos(azs[k]), std::cos(els[k]) * std::sin(azs[k]), std::sin(els[k]));
      view(out, t.centre + dist * vd, t.centre, radius, spacing, rng);
    }
  }
}
}  // namespace

Cloud survey_scene(const Mesh& scene, const std::string& name, const SiteBox& site, std::span<const CloseTarget> targets,
                   const SurveySettings& st, const Vector3d& origin) {
  CounterRng rng(st.seed, 0x5C4A);
  RayBatch batch;
  if (st.kind == SurveyKind::close) {
    close_survey(batch, site, targets, st, rng);
  } else {
    const double coverage = 2.0 / (1 - st.line_overlap);  // passes over a point: two directions × overlap
    const double ps = st.spacing * std::sqrt(coverage);
    flight_lines(batch, site, st, 0, ps, rng);
    flight_lines(batch, site, st, 1, ps, rng);
    ground_stations(batch, site, st, rng);
  }
  const EmbreeScene embree(scene, name);
  std::vector<RayHit> hits(batch.rays.size());
  embree.intersect(batch.rays, hits);
  std::vector<Vector3d> station_offset;
  CounterRng noise(st.seed, 0xA015E);
  for (int k = 0; k < st.ground_stations; ++k)
    station_offset.push_back(st.station_misregistration / std::sqrt(3.0) * Vector3d(draw_zyx([&] { return noise.normal(); }).data()));
  Cloud cloud;
  cloud.origin = origin;
  for (std::size_t i = 0; i < batch.rays.size(); ++i) {
    if (!hits[i].hit) continue;
    const Ray& r = batch.rays[i];
    const Vector3d dir = r.direction.cast<double>(), u = dir.normalized();
    Vector3d p = r.origin.cast<double>() + double(hits[i].t) * dir;
    if (st.kind == SurveyKind::close) {
      p += 0.003 * Vector3d(draw_zyx([&] { return noise.normal(); }).data());
    } else {
      const double range = double(hits[i].t) * dir.norm();
      const double cos_in = std::abs(double(hits[i].normal.cast<double>().dot(u)));
      const double sigma = std::min(st.noise_cap, (st.noise_floor + st.noise_per_m * range) * (2.0 - cos_in));
      p += u * (sigma * noise.normal());
      if (noise.uniform() < st.stray_fraction) p += u * (kStrayReach * (2 * noise.uniform() - 1));
      if (batch.station[i] >= 0) p += station_offset[std::size_t(batch.station[i])];
    }
    cloud.points.push_back(p.cast<float>());
  }
  if (cloud.points.empty()) throw UsageError("synth: the virtual survey saw nothing");
  return cloud;
}

}  // namespace jishou::synth_detail
