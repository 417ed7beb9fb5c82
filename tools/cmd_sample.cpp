// `jishou sample`: a template (mesh file or library code) -> point cloud, by area-uniform sampling
// or by virtual scanning; written as binary PLY (double x/y/z when survey coordinates need it).
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <numbers>

#include "engine/cloud_io.hpp"
#include "engine/sampling.hpp"
#include "library/error.hpp"
#include "library/log.hpp"
#include "tools/command_registry.hpp"
#include "tools/template_source.hpp"

namespace {

struct Options {
  std::string input;
  std::string library;  // empty: the starter library
  std::size_t points = 0;
  double spacing = 0.0;
  int views = 0;
  double elevation = 30.0;
  double distance = 3.0;
  std::size_t rays = 40000;
  double noise = 0.0;
  std::uint64_t seed = 1;
  std::vector<double> at;  // survey position of the template origin (3 values) or empty
  double yaw = 0.0;        // rotation about the template's z axis (degrees)
  std::string match;       // collected cloud whose density area sampling matches
  std::string scale_hint = "1";  // template -> scan scale for --match-density: a number or "eq1"
  std::string out;
  bool json = false;
};

void run(const Options& o) {
  namespace fs = std::filesystem;
  using namespace jishou;
  const auto t0 = std::chrono::steady_clock::now();
  if (fs::path(o.out).extension() != ".ply") throw UsageError(fmt::format("--out {}: must end in .ply", o.out));
  if (!o.match.empty() && (o.views > 0 || o.points > 0 || o.spacing > 0.0))
    throw UsageError("--match-density is area sampling in place of --points/--spacing (and not with --views)");
  if (o.views == 0 && o.match.empty() && (o.points > 0) == (o.spacing > 0.0))
    throw UsageError("area sampling needs exactly one of --points N, --spacing S or --match-density CLOUD");
  if (o.spacing < 0.0 || !std::isfinite(o.spacing)) throw UsageError("--spacing must be > 0");
  const cli::TemplateSource src = cli::resolve_template(o.input, o.library);
  Mesh mesh = src.mesh;
  // Pose: the scan of a template placed in a survey, turned by --yaw about z and moved to --at.
  if (!std::isfinite(o.yaw)) throw UsageError("--yaw must be a finite angle in degrees");
  if (o.yaw != 0.0) {
    const double a = o.yaw * std::numbers::pi / 180.0, c = std::cos(a), s = std::sin(a);
    for (auto& v : mesh.vertices) {
      const double x = v.x(), y = v.y();
      v = Eigen::Vector3f(float(c * x - s * y), float(s * x + c * y), v.z());
    }
    mesh.origin = Eigen::Vector3d(c * mesh.origin.x() - s * mesh.origin.y(), s * mesh.origin.x() + c * mesh.origin.y(),
                                  mesh.origin.z());
  }
  if (!o.at.empty()) {
    const Eigen::Vector3d at(o.at[0], o.at[1], o.at[2]);
    if (!at.allFinite()) throw UsageError("--at needs three finite coordinates");
    mesh.origin += at;
  }

  Cloud cloud;
  nlohmann::json j;
  j["input"] = o.input;
  j["seed"] = o.seed;
  if (!o.at.empty()) j["at"] = o.at;
  j["yaw_deg"] = o.yaw;
  j["area_m2"] = mesh.area();
  if (o.views == 0) {
    if (o.noise != 0.0) throw UsageError("--noise applies to virtual scans only (give --views K)");
    SurfaceSampleSettings s;
    s.points = o.points;
    s.spacing = o.spacing;
    s.seed = o.seed;
    if (!o.match.empty()) {
      // Density matching: the samples, scaled by the hint, get the collected cloud's median spacing.
      const Cloud scan = read_cloud(o.match);
      double hint = 0.0;
      if (o.scale_hint == "eq1") {
        // The seed's Eq. 1: ratio of mean distances from the centroid, scan over a template sample.
        SurfaceSampleSettings probe;
        probe.points = 20000;
        probe.seed = o.seed;
        hint = scale_ratio_eq1(scan, sample_surface(mesh, probe, o.input).cloud);
      } else {
        try {
          std::size_t used = 0;
          hint = std::stod(o.scale_hint, &used);
          if (used != o.scale_hint.size()) hint = 0.0;
        } catch (const std::exception&) {
          hint = 0.0;
        }
      }
      if (!(hint > 0.0 && std::isfinite(hint)))
        throw UsageError(fmt::format("--scale-hint '{}': give a number > 0 or eq1", o.scale_hint));
      s = match_density(mesh, scan, hint, o.seed);
      j["match_density"] = {{"cloud", o.match}, {"scale_hint", hint}, {"cloud_points", scan.size()},
                            {"cloud_median_spacing_m", median_spacing(scan, 20000, o.seed)}};
    }
    SampleResult r = sample_surface(mesh, s, o.input);
    cloud = std::move(r.cloud);
    j["mode"] = "area";
    j["spacing_m"] = r.spacing;  // expected median nearest-neighbour distance
  } else {
    VirtualScanSettings s;
    s.viewpoints = ring_viewpoints(mesh, o.views, o.elevation, o.distance);
    s.rays_per_view = o.rays;
    s.noise_sigma = o.noise;
    s.seed = o.seed;
    s.max_points = o.points;
    if (o.spacing > 0.0) {
      // Ray spacing S at the distance of the mesh centre: angular step S / d.
      const double d = (s.viewpoints[0] - mesh.origin -
                        0.5 * (mesh.local_bounds().first + mesh.local_bounds().second).cast<double>())
                           .norm();
      s.angular_step_deg = o.spacing / d * 180.0 / std::numbers::pi;
    }
    ScanResult r = virtual_scan(mesh, s, o.input);
    cloud = std::move(r.cloud);
    j["mode"] = "scan";
    j["views"] = o.views;
    j["rays"] = r.rays;
    j["hits"] = r.hits;
    j["hits_per_view"] = r.hits_per_view;
    j["noise_sigma_m"] = o.noise;
  }
  if (cloud.size() >= 2) j["median_spacing_m"] = median_spacing(cloud, 20000, o.seed);

  write_cloud_ply(o.out, cloud);

  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  j["points"] = cloud.size();
  j["out"] = o.out;
  j["seconds"] = seconds;
  if (o.json) {
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << fmt::format("points {}\narea {:.6g} m^2\n", cloud.size(), mesh.area());
    if (j.contains("median_spacing_m"))
      std::cout << fmt::format("median spacing {:.6g} m\n", j["median_spacing_m"].get<double>());
    if (o.views > 0) std::cout << fmt::format("rays {} hits {}\n", j["rays"].get<std::size_t>(), j["hits"].get<std::size_t>());
    std::cout << fmt::format("seconds {:.3f}\nwrote {}\n", seconds, o.out);
  }
  log_info("sample: {} points from {} -> {}", cloud.size(), o.input, o.out);
}

void setup(CLI::App& app, int&) {
  auto opts = std::make_shared<Options>();
  auto* sub = app.add_subcommand("sample", "Turn a template (library code or mesh file) into a point cloud (area "
                                           "sampling or virtual scan)");
  sub->add_option("TEMPLATE", opts->input,
                  "Library code (e.g. SARDEZS04) or mesh file (.obj .ply .stl .off .gltf .glb)")
      ->required();
  sub->add_option("--library", opts->library, "Library folder for a code (default: the starter library)");
  auto* pts = sub->add_option("--points", opts->points,
                              "Area mode: number of samples. Scan mode: keep at most N hits");
  auto* sp = sub->add_option("--spacing", opts->spacing,
                             "Area mode: target median nearest-neighbour distance (m). Scan mode: ray spacing "
                             "at the mesh centre (m)");
  pts->excludes(sp);
  sub->add_option("--views", opts->views, "Virtual scan from K viewpoints on a ring (0 = area sampling)")
      ->check(CLI::Range(0, 10000));
  sub->add_option("--elevation", opts->elevation, "Ring elevation above the xy plane (degrees)")
      ->capture_default_str();
  sub->add_option("--distance", opts->distance, "Ring radius in bounding-sphere radii (> 1)")->capture_default_str();
  sub->add_option("--rays", opts->rays, "Scan mode without --spacing: rays per view")->capture_default_str();
  sub->add_option("--noise", opts->noise, "Scan mode: Gaussian noise sigma per coordinate (m)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--seed", opts->seed, "Random seed (same seed, same cloud)")->capture_default_str();
  sub->add_option("--match-density", opts->match,
                  "Area mode: as many samples as give this collected cloud's median spacing (.ply .pcd .las ...)");
  sub->add_option("--scale-hint", opts->scale_hint,
                  "With --match-density: template -> cloud scale, a number or eq1 (the seed's Eq. 1 ratio)")
      ->capture_default_str();
  sub->add_option("--at", opts->at, "Place the template origin at X Y Z (survey coordinates, m)")->expected(3);
  sub->add_option("--yaw", opts->yaw, "Turn the template about its z axis first (degrees)");
  sub->add_option("--out", opts->out, "Output cloud (.ply, binary, with normals)")->required();
  sub->add_flag("--json", opts->json, "Print the summary as JSON");
  sub->footer(jishou::cli::example("jishou sample SARDEZS04 --spacing 0.005 --views 6 --noise 0.001 --at 500000 "
                                   "4400000 50 --yaw 30 --out lion_scan.ply") +
              "  jishou sample lion.obj --points 100000 --out lion_cloud.ply\n"
              "  jishou sample SARDEZS04 --match-density survey_crop.las --scale-hint eq1 --out lion_dense.ply\n");
  sub->callback([opts] { run(*opts); });
}

}  // namespace
JISHOU_REGISTER_COMMAND(300, setup);
