#include "engine/sampling.hpp"

#include <fmt/format.h>
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "engine/embree_scene.hpp"
#include "engine/kdtree.hpp"
#include "library/error.hpp"
#include "library/random.hpp"

namespace jishou {
namespace {

constexpr std::size_t kGrain = 1024;

// Bounding-box centre and bounding-sphere radius (about that centre) of the local vertices.
struct Sphere {
  Eigen::Vector3d centre;
  double radius;
};
Sphere bounding_sphere(const Mesh& mesh) {
  const auto [lo, hi] = mesh.local_bounds();
  Sphere s{0.5 * (lo.cast<double>() + hi.cast<double>()), 0.0};
  for (const auto& v : mesh.vertices) s.radius = std::max(s.radius, (v.cast<double>() - s.centre).norm());
  return s;
}

Eigen::Vector3d face_normal_d(const Mesh& mesh, std::size_t f, double* area) {
  const auto& t = mesh.faces[f];
  const Eigen::Vector3d p0 = mesh.vertices[t[0]].cast<double>();
  const Eigen::Vector3d n = (mesh.vertices[t[1]].cast<double>() - p0).cross(mesh.vertices[t[2]].cast<double>() - p0);
  const double len = n.norm();
  *area = 0.5 * len;
  return len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}

}  // namespace

std::size_t points_for_spacing(double area, double spacing) {
  if (!(spacing > 0.0) || !std::isfinite(spacing))
    throw UsageError(fmt::format("sampling spacing must be finite and > 0 (got {})", spacing));
  const double n = std::round(std::numbers::ln2 * area / (std::numbers::pi * spacing * spacing));
  if (!(n < 1e10)) throw UsageError(fmt::format("spacing {} m on {} m^2 needs {:.3g} points (too many)", spacing, area, n));
  return std::max<std::size_t>(1, std::size_t(n));
}

double spacing_for_points(double area, std::size_t n) {
  return n == 0 ? 0.0 : std::sqrt(std::numbers::ln2 * area / (std::numbers::pi * double(n)));
}

SampleResult sample_surface(const Mesh& mesh, const SurfaceSampleSettings& settings, const std::string& name) {
  const bool by_count = settings.points > 0;
  const bool by_spacing = settings.spacing != 0.0;
  if (by_count == by_spacing)
    throw UsageError("surface sampling needs exactly one of a point count or a spacing");
  validate_mesh_for_sampling(mesh, name);
  const std::size_t nf = mesh.faces.size();
  std::vector<double> cumulative(nf);
  std::vector<Eigen::Vector3f> normals(nf);
  double total = 0.0;
  std::size_t last_positive = 0;
  for (std::size_t f = 0; f < nf; ++f) {
    double a = 0.0;
    normals[f] = face_normal_d(mesh, f, &a).cast<float>();
    total += a;
    cumulative[f] = total;
    if (a > 0.0) last_positive = f;
  }
  SampleResult result;
  result.area = total;
  result.faces = nf;
  const std::size_t n = by_count ? settings.points : points_for_spacing(total, settings.spacing);
  result.spacing = spacing_for_points(total, n);
  Cloud& cloud = result.cloud;
  cloud.origin = mesh.origin;
  cloud.points.resize(n);
  cloud.normals.resize(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const auto& range) {
    for (std::size_t i = range.begin(); i < range.end(); ++i) {
      CounterRng rng(settings.seed, i);
      const double u = rng.uniform() * total;
      // First face whose cumulative area exceeds u: zero-area faces are never chosen.
      std::size_t f = std::size_t(std::upper_bound(cumulative.begin(), cumulative.end(), u) - cumulative.begin());
      if (f >= nf) f = last_positive;
      const auto& t = mesh.faces[f];
      const double s = std::sqrt(rng.uniform());
      const double r2 = rng.uniform();
      const Eigen::Vector3d p = (1.0 - s) * mesh.vertices[t[0]].cast<double>() +
                                s * (1.0 - r2) * mesh.vertices[t[1]].cast<double>() +
                                s * r2 * mesh.vertices[t[2]].cast<double>();
      cloud.points[i] = p.cast<float>();
      cloud.normals[i] = normals[f];
    }
  });
  return result;
}

std::vector<Eigen::Vector3d> ring_viewpoints(const Mesh& mesh, int count, double elevation_deg,
                                             double distance_factor, double azimuth0_deg) {
  validate_mesh_for_sampling(mesh, "mesh");
  if (count < 1) throw UsageError(fmt::format("ring of viewpoints needs count >= 1 (got {})", count));
  if (!(distance_factor > 1.0) || !std::isfinite(distance_factor))
    throw UsageError(fmt::format("viewpoint distance factor must be > 1 (got {})", distance_factor));
  if (!std::isfinite(elevation_deg) || !std::isfinite(azimuth0_deg))
    throw UsageError("viewpoint elevation and azimuth must be finite");
  const Sphere s = bounding_sphere(mesh);
  const double d = distance_factor * s.radius;
  const double el = elevation_deg * std::numbers::pi / 180.0;
  std::vector<Eigen::Vector3d> out;
  for (int k = 0; k < count; ++k) {
    const double az = (azimuth0_deg + 360.0 * k / count) * std::numbers::pi / 180.0;
    const Eigen::Vector3d dir(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    out.push_back(mesh.origin + s.centre + d * dir);
  }
  return out;
}

ScanResult virtual_scan(const Mesh& mesh, const VirtualScanSettings& settings, const std::string& name) {
  if (settings.viewpoints.empty()) throw UsageError("virtual scan needs at least one viewpoint");
  if (!(settings.jitter >= 0.0 && settings.jitter <= 1.0))
    throw UsageError(fmt::format("virtual scan jitter must be in [0, 1] (got {})", settings.jitter));
  if (!(settings.noise_sigma >= 0.0) || !std::isfinite(settings.noise_sigma))
    throw UsageError(fmt::format("virtual scan noise sigma must be finite and >= 0 (got {})", settings.noise_sigma));
  if (!(settings.angular_step_deg >= 0.0) || !std::isfinite(settings.angular_step_deg))
    throw UsageError(fmt::format("virtual scan angular step must be finite and >= 0 (got {})", settings.angular_step_deg));
  if (settings.angular_step_deg == 0.0 && settings.rays_per_view == 0)
    throw UsageError("virtual scan needs rays_per_view > 0 or an angular step");
  const EmbreeScene scene(mesh, name);
  const Sphere sphere = bounding_sphere(mesh);

  ScanResult result;
  result.cloud.origin = mesh.origin;
  std::vector<std::uint8_t> hit;
  std::vector<Eigen::Vector3f> pts, nrm;
  std::uint64_t ray_base = 0;  // global index of the view's first ray: the RNG stream of each ray
  for (std::size_t v = 0; v < settings.viewpoints.size(); ++v) {
    const Eigen::Vector3d vp = settings.viewpoints[v] - mesh.origin;  // local, in double
    if (!vp.allFinite()) throw UsageError(fmt::format("viewpoint {} is not finite", v));
    const double dist = (sphere.centre - vp).norm();
    if (!(dist > sphere.radius * (1.0 + 1e-9)))
      throw UsageError(fmt::format("{}: viewpoint {} lies inside the mesh's bounding sphere (distance {} m, radius {} m)",
                                   name, v, dist, sphere.radius));
    const double half = std::asin(sphere.radius / dist);
    const Eigen::Vector3d fwd = (sphere.centre - vp) / dist;
    const Eigen::Vector3d ref = std::abs(fwd.z()) < 0.99 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
    const Eigen::Vector3d right = fwd.cross(ref).normalized();
    const Eigen::Vector3d up = right.cross(fwd);
    double g_real = settings.angular_step_deg > 0.0
                        ? std::ceil(2.0 * half / (settings.angular_step_deg * std::numbers::pi / 180.0))
                        : std::round(std::sqrt(double(settings.rays_per_view)));
    g_real = std::max(1.0, g_real);
    if (g_real * g_real > 5e7)
      throw UsageError(fmt::format("virtual scan: {:.3g} rays per view is too many (limit 5e7)", g_real * g_real));
    const std::size_t g = std::size_t(g_real);
    const std::size_t nrays = g * g;
    const double cell = 2.0 * half / double(g);
    hit.assign(nrays, 0);
    pts.resize(nrays);
    nrm.resize(nrays);
    const Eigen::Vector3f origin_f = vp.cast<float>();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nrays, kGrain), [&](const auto& range) {
      for (std::size_t j = range.begin(); j < range.end(); ++j) {
        CounterRng rng(settings.seed, ray_base + j);
        const double jx = settings.jitter * (rng.uniform() - 0.5);
        const double jy = settings.jitter * (rng.uniform() - 0.5);
        const double ax = -half + (double(j % g) + 0.5 + jx) * cell;
        const double ay = -half + (double(j / g) + 0.5 + jy) * cell;
        Ray ray;
        ray.origin = origin_f;
        ray.direction = (fwd + std::tan(ax) * right + std::tan(ay) * up).normalized().cast<float>();
        const RayHit h = scene.intersect(ray);
        if (!h.hit) continue;
        Eigen::Vector3d p = origin_f.cast<double>() + double(h.t) * ray.direction.cast<double>();
        if (settings.noise_sigma > 0.0) {
          const double nx = rng.normal(), ny = rng.normal(), nz = rng.normal();
          p += settings.noise_sigma * Eigen::Vector3d(nx, ny, nz);
        }
        Eigen::Vector3f n = h.normal;
        if (n.cast<double>().dot(vp - p) < 0.0) n = -n;
        hit[j] = 1;
        pts[j] = p.cast<float>();
        nrm[j] = n;
      }
    });
    std::size_t count = 0;
    for (std::size_t j = 0; j < nrays; ++j) {
      if (!hit[j]) continue;
      result.cloud.points.push_back(pts[j]);
      result.cloud.normals.push_back(nrm[j]);
      ++count;
    }
    result.hits_per_view.push_back(count);
    result.rays += nrays;
    result.hits += count;
    ray_base += nrays;
  }

  if (settings.max_points > 0 && result.cloud.size() > settings.max_points) {
    // Uniform subset: keep the max_points hits with the smallest random keys, in hit order.
    const std::size_t n = result.cloud.size();
    std::vector<std::pair<std::uint64_t, std::size_t>> keys(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const auto& range) {
      for (std::size_t i = range.begin(); i < range.end(); ++i)
        keys[i] = {CounterRng(settings.seed ^ 0x5EB5A3D1C0FFEEull, i).next_u64(), i};
    });
    std::nth_element(keys.begin(), keys.begin() + std::ptrdiff_t(settings.max_points), keys.end());
    std::vector<std::size_t> keep(settings.max_points);
    for (std::size_t i = 0; i < settings.max_points; ++i) keep[i] = keys[i].second;
    std::sort(keep.begin(), keep.end());
    Cloud sub;
    sub.origin = result.cloud.origin;
    sub.points.reserve(keep.size());
    sub.normals.reserve(keep.size());
    for (const std::size_t i : keep) {
      sub.points.push_back(result.cloud.points[i]);
      sub.normals.push_back(result.cloud.normals[i]);
    }
    result.cloud = std::move(sub);
  }
  return result;
}

double mean_centroid_distance(const Cloud& cloud) {
  if (cloud.empty()) throw DataError("cloud: mean centroid distance of an empty cloud");
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : cloud.points) c += p.cast<double>();
  c /= double(cloud.size());
  double sum = 0.0;
  for (const auto& p : cloud.points) sum += (p.cast<double>() - c).norm();
  const double mean = sum / double(cloud.size());
  if (!std::isfinite(mean)) throw DataError("cloud: non-finite coordinates");
  return mean;
}

double scale_ratio_eq1(const Cloud& scan, const Cloud& template_cloud) {
  const double t = mean_centroid_distance(template_cloud);
  if (!(t > 0.0)) throw DataError("template cloud: every point is at its centroid (Eq. 1 ratio undefined)");
  return mean_centroid_distance(scan) / t;
}

double median_spacing(const Cloud& cloud, std::size_t max_queries, std::uint64_t seed) {
  const std::size_t n = cloud.size();
  if (n < 2) throw DataError(fmt::format("cloud: median spacing needs at least 2 points (has {})", n));
  if (max_queries == 0) throw UsageError("median spacing needs max_queries > 0");
  const KdTree tree(cloud.points);
  std::vector<std::uint32_t> queries(n);
  for (std::size_t i = 0; i < n; ++i) queries[i] = std::uint32_t(i);
  if (n > max_queries) {  // partial Fisher-Yates: a uniform subset without replacement
    CounterRng rng(seed, 0);
    for (std::size_t i = 0; i < max_queries; ++i) std::swap(queries[i], queries[i + rng.below(n - i)]);
    queries.resize(max_queries);
  }
  std::vector<double> d(queries.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, queries.size(), kGrain), [&](const auto& range) {
    std::uint32_t idx[2];
    float sq[2];
    for (std::size_t i = range.begin(); i < range.end(); ++i) {
      tree.knn(cloud.points[queries[i]], 2, idx, sq);
      d[i] = std::sqrt(double(sq[1]));  // sq[0] is the point itself (or a duplicate at 0)
    }
  });
  std::sort(d.begin(), d.end());
  const std::size_t m = d.size();
  return m % 2 ? d[m / 2] : 0.5 * (d[m / 2 - 1] + d[m / 2]);
}

SurfaceSampleSettings match_density(const Mesh& mesh, const Cloud& scan, double scale_hint, std::uint64_t seed) {
  if (!(scale_hint > 0.0) || !std::isfinite(scale_hint))
    throw UsageError(fmt::format("density matching needs a finite scale hint > 0 (got {})", scale_hint));
  validate_mesh_for_sampling(mesh, "mesh");
  const double s = median_spacing(scan, 20000, seed);
  if (!(s > 0.0)) throw DataError("scan cloud: median nearest-neighbour distance is 0 (duplicate points?)");
  SurfaceSampleSettings out;
  out.spacing = 0.0;
  out.points = points_for_spacing(mesh.area(), s / scale_hint);
  out.seed = seed;
  return out;
}

std::vector<bool> exterior_samples(const Mesh& mesh, const std::vector<Eigen::Vector3f>& points,
                                   const std::vector<Eigen::Vector3f>& normals, int directions, const std::string& name) {
  std::vector<bool> out(points.size(), false);
  if (points.empty() || directions < 1) return out;
  if (!normals.empty() && normals.size() != points.size())
    throw UsageError(fmt::format("{}: {} normals for {} points", name, normals.size(), points.size()));
  Mesh local = mesh;
  local.origin.setZero();
  const EmbreeScene scene(local, name);
  const auto [lo, hi] = local.local_bounds();
  // Rays start this far off the surface (relative to the mesh's size): past float noise on the
  // sample's own face, far under any feature a template has.
  const float eps = 1e-5f * std::max(1e-6f, (hi - lo).maxCoeff());
  std::vector<std::uint32_t> open(points.size());
  for (std::size_t i = 0; i < open.size(); ++i) open[i] = std::uint32_t(i);
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  // Pass k: −2 along each normal, −1 against it (most exterior samples leave at once), then the
  // sphere's directions.
  for (int k = normals.empty() ? 0 : -2; k < directions && !open.empty(); ++k) {
    const double z = 1.0 - (2.0 * k + 1.0) / double(directions), r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const Eigen::Vector3f fixed = Eigen::Vector3d(r * std::cos(golden * k), r * std::sin(golden * k), z).cast<float>();
    std::vector<Ray> rays(open.size());
    for (std::size_t j = 0; j < open.size(); ++j) {
      const Eigen::Vector3f d = k == -2 ? normals[open[j]] : k == -1 ? Eigen::Vector3f(-normals[open[j]]) : fixed;
      rays[j].origin = points[open[j]] + eps * d;
      rays[j].direction = d;
      rays[j].tnear = eps;
    }
    std::vector<RayHit> hits(rays.size());
    scene.intersect(rays, hits);
    std::vector<std::uint32_t> still;
    for (std::size_t j = 0; j < open.size(); ++j) {
      if (hits[j].hit) still.push_back(open[j]);
      else out[open[j]] = true;
    }
    open.swap(still);
  }
  return out;
}

}  // namespace jishou
