#include "synth/case_generator.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <nlohmann/json.hpp>

#include "engine/cloud_io.hpp"
#include "engine/sampling.hpp"
#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "library/mesh_io.hpp"
#include "library/random.hpp"

namespace jishou {

namespace {

constexpr double kAnisoHalfRange = 0.12;            // per-axis scale within ±this of the common scale
constexpr double kOneSidedArcDeg = 40;              // a one-sided survey's stations within this arc
constexpr std::size_t kPointsPerRayBudget = 10000;  // the rays per view grow with the points asked beyond this
constexpr double kStationOutside = 1.1;             // a station at least this × the scene's bounding radius away

void add_box(Mesh& m, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Eigen::Matrix3d& R,
             const Eigen::Vector3d& t) {
  const auto base = std::uint32_t(m.vertices.size());
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d c((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z());
    m.vertices.push_back((R * c + t).cast<float>());
  }
  const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (const auto& q : f) m.faces.push_back({base + std::uint32_t(q[0]), base + std::uint32_t(q[1]), base + std::uint32_t(q[2])});
}

// A corrugated roof plane: starts at the ridge foot (local y = y0, z = z0) and falls away at `slope`
// along ±y, with tiles as a sinusoid along x of period `period`.
void add_roof(Mesh& m, double length, double y0, double z0, double depth, double slope, double side, double period,
              const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  const int nx = std::max(8, int(length / period * 6)), ny = 24;
  const auto base = std::uint32_t(m.vertices.size());
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const double x = -length / 2 + length * i / nx;
      const double run = depth * j / ny;
      const double y = side * (y0 + run * std::cos(slope));
      const double z = z0 - run * std::sin(slope) + 0.25 * period * 0.5 * std::sin(2 * M_PI * x / period);
      m.vertices.push_back((R * Eigen::Vector3d(x, y, z) + t).cast<float>());
    }
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const std::uint32_t a = base + std::uint32_t(j * (nx + 1) + i), b = a + 1, c = a + std::uint32_t(nx + 1), d = c + 1;
      m.faces.push_back({a, b, c});
      m.faces.push_back({b, d, c});
    }
}

void append(Mesh& dst, const Mesh& src, const Eigen::Matrix3d& L, const Eigen::Vector3d& t) {
  const auto base = std::uint32_t(dst.vertices.size());
  for (std::size_t i = 0; i < src.vertices.size(); ++i) dst.vertices.push_back((L * src.vertex(i) + t).cast<float>());
  for (const auto& f : src.faces) dst.faces.push_back({base + f[0], base + f[1], base + f[2]});
}

// A scanner station inside the scene's bounding sphere (a large component's clutter reaches past
// the drawn distance) moves out along its direction from the centre to kStationOutside × the radius.
Eigen::Vector3d outside_of(const Mesh& scene, const Eigen::Vector3d& station) {
  const auto [lo, hi] = scene.local_bounds();
  const Eigen::Vector3d centre = 0.5 * (lo.cast<double>() + hi.cast<double>());
  double radius = 0;
  for (const auto& v : scene.vertices) radius = std::max(radius, (v.cast<double>() - centre).norm());
  const Eigen::Vector3d d = station - centre;
  if (d.norm() > radius * kStationOutside) return station;
  return centre + d.normalized() * radius * kStationOutside;
}

Eigen::Matrix3d rotation_taking(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  return Eigen::Quaterniond::FromTwoVectors(from, to).toRotationMatrix();
}

}  // namespace

BenchCase generate_case(const Mesh& mesh_in, const CaseSpec& spec) {
  if (mesh_in.faces.empty()) throw UsageError("case generator: empty template mesh");
  CounterRng rng(spec.seed, 0xCA5E);
  BenchCase c;
  c.name = spec.name;
  c.tolerance_m = spec.tolerance_m;
  // Template frame: the mesh scaled about its origin so that its largest extent is size_m.
  {
    const auto [lo, hi] = mesh_in.local_bounds();
    const double ext = double((hi - lo).maxCoeff());
    c.templ = mesh_in;
    const double k = spec.size_m / ext;
    for (auto& v : c.templ.vertices) v *= float(k);
    c.templ.origin *= k;
  }
  // Pose: R = R_tilt · R_z(yaw) · R_up; scale log-uniform in [0.8, 1.2].
  const Eigen::Matrix3d R_up = rotation_taking(spec.up.normalized(), Eigen::Vector3d::UnitZ());
  const double yaw = 2 * M_PI * rng.uniform();
  const double tilt = 5.0 * M_PI / 180 * rng.uniform();
  const double tilt_az = 2 * M_PI * rng.uniform();
  const Eigen::Matrix3d R_tilt =
      Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(tilt_az), std::sin(tilt_az), 0)).toRotationMatrix();
  const Eigen::Matrix3d R = R_tilt * Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R_up;
  const double common = std::exp(std::log(0.8) + (std::log(1.2) - std::log(0.8)) * rng.uniform());
  Eigen::Vector3d s = Eigen::Vector3d::Constant(common);
  if (spec.anisotropic && spec.aniso_min_spread > 0) {
    // Smallest and largest axes at common·(1 ∓ h), h at least what the spread needs; the third between.
    const double h_min = spec.aniso_min_spread / (2 + spec.aniso_min_spread);
    const double h = h_min + (kAnisoHalfRange - h_min) * rng.uniform();
    const Eigen::Vector3d f(1 - h, 1 + h * (2 * rng.uniform() - 1), 1 + h);
    static constexpr int kOrders[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    const auto& o = kOrders[rng.below(6)];
    for (int j = 0; j < 3; ++j) s(o[j]) = common * f(j);
  } else if (spec.anisotropic) {
    for (int j = 0; j < 3; ++j) s(j) = common * (1 + kAnisoHalfRange * (2 * rng.uniform() - 1));
  }
  const Eigen::Matrix3d L = R * s.asDiagonal();
  // World placement before the offset: the component's base centre at the origin, ridge below.
  Mesh comp_world;
  append(comp_world, c.templ, L, Eigen::Vector3d::Zero());
  const auto [wlo, whi] = comp_world.local_bounds();
  const Eigen::Vector3d base_centre(0.5 * (wlo.x() + whi.x()), 0.5 * (wlo.y() + whi.y()), wlo.z());
  Eigen::Vector3d t = -base_centre;
  const double size = double((whi - wlo).maxCoeff());
  Mesh scene;
  append(scene, c.templ, L, t);
  const Eigen::Vector3d ext_w = (whi - wlo).cast<double>();
  if (spec.clutter) {
    // The ridge runs along the principal axis of the footprint; base sunk 0.2 % of the size.
    Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& v : scene.vertices) mean += v.head<2>().cast<double>();
    mean /= double(scene.vertices.size());
    for (const auto& v : scene.vertices) {
      const Eigen::Vector2d d = v.head<2>().cast<double>() - mean;
      C += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
    const Eigen::Vector2d ax = es.eigenvectors().col(1);
    const double az = std::atan2(ax.y(), ax.x());
    const Eigen::Matrix3d Rr = R_tilt * Eigen::AngleAxisd(az, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const double width = std::max(0.12, 0.6 * std::min(ext_w.x(), ext_w.y())) * (0.8 + 0.4 * rng.uniform());
    const double height = 0.3 * size + 0.1;
    const double sink = 0.002 * size;
    const Eigen::Vector3d ridge_top(mean.x(), mean.y(), sink);
    add_box(scene, {-2.0 * size - 0.5, -width / 2, -height}, {2.0 * size + 0.5, width / 2, 0}, Rr, ridge_top);
    const double slope = (22 + 13 * rng.uniform()) * M_PI / 180;
    const int sides = rng.uniform() < 0.5 ? 1 : 2;
    const double period = 0.15 + 0.1 * rng.uniform();
    for (int sd = 0; sd < sides; ++sd)
      add_roof(scene, 4.0 * size + 1.0, width / 2, -height, 1.5 * size + 1.0, slope, sd == 0 ? 1.0 : -1.0, period, Rr,
               ridge_top);
  }
  // Viewpoints: 3–6, elevation 20–70° (30 %: one at 5–15°), 6–25 m, full circle or a partial arc;
  // one-sided: one or two within a 40° arc.
  VirtualScanSettings vs;
  vs.seed = spec.seed;
  const int views = spec.one_sided ? 1 + int(rng.below(2)) : 3 + int(rng.below(4));
  const double arc = spec.one_sided ? kOneSidedArcDeg * M_PI / 180
                     : spec.partial ? (120 + 80 * rng.uniform()) * M_PI / 180
                                    : 2 * M_PI;
  const double az0 = 2 * M_PI * rng.uniform();
  const bool low = rng.uniform() < 0.3;
  const Eigen::Vector3d aim(0, 0, 0.5 * ext_w.z());
  for (int v = 0; v < views; ++v) {
    const double el = (low && v == 0 ? 5 + 10 * rng.uniform() : 20 + 50 * rng.uniform()) * M_PI / 180;
    const bool in_arc = spec.partial || spec.one_sided;
    const double az = az0 + arc * (in_arc ? (v + rng.uniform() * 0.5) / views : (v + 0.5 * rng.uniform()) / views);
    const double dist = 6 + 19 * rng.uniform();
    vs.viewpoints.push_back(outside_of(scene, aim + dist * Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el))));
  }
  vs.rays_per_view = (spec.clutter ? 250000 : 60000) * std::max<std::size_t>(1, spec.points / kPointsPerRayBudget);
  vs.noise_sigma = spec.noise_sigma_m;
  const ScanResult scanned = virtual_scan(scene, vs, spec.name);
  // Crop: the component box + 0.25·size + 0.05 m horizontally, down to 0.35·size + 0.1 m below the top of the ridge.
  const double mh = 0.25 * size + 0.05;
  const Eigen::Vector3d clo = wlo.cast<double>() + t - Eigen::Vector3d(mh, mh, 0.35 * size + 0.1);
  const Eigen::Vector3d chi = whi.cast<double>() + t + Eigen::Vector3d(mh, mh, 0.05 * size);
  std::vector<Eigen::Vector3d> hits;
  for (std::size_t i = 0; i < scanned.cloud.size(); ++i) {
    const Eigen::Vector3d p = scanned.cloud.point(i);
    if ((p.array() >= clo.array()).all() && (p.array() <= chi.array()).all()) hits.push_back(p);
  }
  if (hits.size() < 10) throw DataError(spec.name + ": the virtual survey saw fewer than 10 points");
  const std::size_t n_out = std::size_t(std::llround(spec.outlier_ratio * double(spec.points)));
  const std::size_t n_surface = std::min(hits.size(), spec.points - std::min(spec.points, n_out));
  // Uniform subsample of the hits (partial Fisher–Yates), then outliers in the bounding box.
  for (std::size_t i = 0; i < n_surface; ++i) std::swap(hits[i], hits[i + rng.below(hits.size() - i)]);
  hits.resize(n_surface);
  Eigen::Vector3d blo = hits[0], bhi = hits[0];
  for (const auto& p : hits) {
    blo = blo.cwiseMin(p);
    bhi = bhi.cwiseMax(p);
  }
  for (std::size_t i = 0; i < n_out; ++i)
    hits.push_back(blo + (bhi - blo).cwiseProduct(Eigen::Vector3d(draw_zyx([&] { return rng.uniform(); }).data())));
  for (std::size_t i = 0; i + 1 < hits.size(); ++i) std::swap(hits[i], hits[i + rng.below(hits.size() - i)]);
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  if (spec.offset) {  // north drawn before east (draw_zyx)
    const double north = 4400000 + 1000 * rng.uniform();
    offset = Eigen::Vector3d(500000 + 1000 * rng.uniform(), north, 50);
  }
  c.scan.origin = offset;
  for (const auto& p : hits) c.scan.points.push_back(p.cast<float>());
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = L;
  T.topRightCorner<3, 1>() = t + offset;
  c.truth = T;
  return c;
}

void write_bench_case(const BenchCase& c, const CaseSpec& spec, const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  write_mesh(dir / "template.ply", c.templ);
  CloudWriteSettings ws;
  write_cloud_ply(dir / "scan.ply", c.scan, ws);
  nlohmann::ordered_json j;
  j["name"] = c.name;
  j["template"] = "template.ply";
  j["scan"] = "scan.ply";
  nlohmann::json T = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) T.push_back({(*c.truth)(r, 0), (*c.truth)(r, 1), (*c.truth)(r, 2), (*c.truth)(r, 3)});
  j["truth"] = {{"T", T}};
  j["tolerance_m"] = c.tolerance_m;
  if (c.region) j["region"] = {{"min", {c.region->first.x(), c.region->first.y(), c.region->first.z()}},
                               {"max", {c.region->second.x(), c.region->second.y(), c.region->second.z()}}};
  j["noise_sigma_m"] = spec.noise_sigma_m;
  j["outlier_ratio"] = spec.outlier_ratio;
  j["clutter"] = spec.clutter;
  j["points"] = c.scan.size();
  j["seed"] = spec.seed;
  j["info"] = {{"generator", "jishou-casegen-1"},
               {"partial", spec.partial},
               {"anisotropic", spec.anisotropic},
               {"offset", spec.offset},
               {"template_size_m", spec.size_m}};
  if (spec.aniso_min_spread > 0) j["info"]["aniso_min_spread"] = spec.aniso_min_spread;
  if (spec.one_sided) j["info"]["one_sided"] = true;
  write_text_atomic(dir / "case.json", j.dump(1) + "\n");
}

}  // namespace jishou
