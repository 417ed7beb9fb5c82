// Template mesh -> point cloud: area-uniform surface sampling, virtual scanning with Embree, and
// density matching to a collected scan. Outputs are Clouds in the mesh frame (cloud.origin =
// mesh.origin, points = local coordinates) with unit normals. Every result depends only on the
// inputs and the seed, never on the thread count (point i draws from CounterRng(seed, i)).
// `name` arguments are used in error messages (DataError "NAME: problem" for a bad mesh).
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "engine/cloud.hpp"
#include "library/mesh.hpp"

namespace jishou {

// Area-uniform i.i.d. samples. Exactly one of `points` / `spacing` must be > 0.
struct SurfaceSampleSettings {
  std::size_t points = 0;  // number of samples
  // Target median nearest-neighbour distance (m), used when points == 0. For i.i.d. uniform
  // points of density L the median NN distance is sqrt(ln2 / (pi L)), so N = ln2 A / (pi S^2).
  // (The hexagonal-lattice count A / (S^2 sqrt(3)/2) would give a median NN of only 0.44 S.)
  double spacing = 0.0;
  std::uint64_t seed = 1;
};

struct SampleResult {
  Cloud cloud;            // points on the surface, normals = unit face normals (v1-v0)x(v2-v0)
  double area = 0.0;      // mesh surface area (m^2)
  double spacing = 0.0;   // expected median NN distance of the samples (m), from the count
  std::size_t faces = 0;  // triangles in the mesh
};

// The sample count that spacing mode uses: max(1, round(ln2 * area / (pi * spacing^2))).
std::size_t points_for_spacing(double area, double spacing);
// The expected median NN distance of n i.i.d. uniform samples on `area`: sqrt(ln2 area / (pi n)).
double spacing_for_points(double area, std::size_t n);

SampleResult sample_surface(const Mesh& mesh, const SurfaceSampleSettings& settings,
                            const std::string& name = "mesh");

struct VirtualScanSettings {
  std::vector<Eigen::Vector3d> viewpoints;  // scanner positions, full mesh coordinates (m)
  // Each view casts a g x g grid of rays over the bounding sphere's angular extent, seen from the
  // viewpoint looking at the bounding-box centre: g = ceil(2 * half_angle / angular_step) when
  // angular_step_deg > 0, else g = round(sqrt(rays_per_view)).
  std::size_t rays_per_view = 40000;
  double angular_step_deg = 0.0;
  double jitter = 1.0;       // each ray moves uniformly within +-jitter/2 of its grid cell (0..1)
  double noise_sigma = 0.0;  // Gaussian noise per coordinate on every hit (m)
  std::size_t max_points = 0;  // keep a uniform random subset of at most this many hits; 0 = all
  std::uint64_t seed = 1;
};

struct ScanResult {
  Cloud cloud;  // hits ordered by (view, ray); normals unit and facing the viewpoint
  std::size_t rays = 0;  // rays cast
  std::size_t hits = 0;  // rays that hit the mesh (before max_points)
  std::vector<std::size_t> hits_per_view;
};

// Which surface samples can be seen from outside the mesh: sample i is exterior when a ray along
// its normal, against it, or along one of `directions` (a Fibonacci sphere) leaves it without
// hitting the mesh. Samples on faces inside a closed part (a primitive sunk into another) or deep
// in a closed pocket are not; a scanner never sees them. `points` (and `normals`, one per point or
// none) in the mesh's local frame, as sample_surface gives them.
std::vector<bool> exterior_samples(const Mesh& mesh, const std::vector<Eigen::Vector3f>& points,
                                   const std::vector<Eigen::Vector3f>& normals, int directions = 32,
                                   const std::string& name = "mesh");

// Throws UsageError for no viewpoints or a viewpoint inside the bounding sphere.
ScanResult virtual_scan(const Mesh& mesh, const VirtualScanSettings& settings, const std::string& name = "mesh");

// `count` viewpoints evenly spaced in azimuth (starting at azimuth0_deg, from +x towards +y) at
// `elevation_deg` above the xy plane, at distance_factor x bounding-sphere radius from the
// bounding-box centre; full mesh coordinates.
std::vector<Eigen::Vector3d> ring_viewpoints(const Mesh& mesh, int count, double elevation_deg,
                                             double distance_factor, double azimuth0_deg = 0.0);

// Mean distance of the points from their centroid (m), in double. Throws DataError when empty.
double mean_centroid_distance(const Cloud& cloud);
// The seed's Eq. 1 scale ratio: mean_centroid_distance(scan) / mean_centroid_distance(template).
double scale_ratio_eq1(const Cloud& scan, const Cloud& template_cloud);
// Median nearest-neighbour distance (m) over up to `max_queries` points picked with `seed`
// (all points when the cloud is smaller). Throws DataError with fewer than 2 points.
double median_spacing(const Cloud& cloud, std::size_t max_queries = 20000, std::uint64_t seed = 1);
// Settings for sample_surface whose samples, once scaled by `scale_hint` (template -> scan
// units), have the scan's median NN spacing: points = points_for_spacing(area, median_spacing(scan) / scale_hint).
SurfaceSampleSettings match_density(const Mesh& mesh, const Cloud& scan, double scale_hint,
                                    std::uint64_t seed = 1);

}  // namespace jishou
