#include "scheduler/component_views.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>

#include "engine/embree_scene.hpp"
#include "scheduler/export_model.hpp"
#include "scheduler/image_draw.hpp"

namespace jishou {
using Eigen::Vector3d;

namespace {

constexpr double kScaleBarM = 0.10;     // the scale bar's length (m)
constexpr double kRayBackoffM = 100.0;  // rays start this far in front of the crop's centre

// An orthographic camera: looking along `f`, `r` to the right, `u` up, `px` metres per pixel.
struct Camera {
  Vector3d centre, f, r, u;
  double px = 1;
  int size = 1;
  // Pixel (x, y) of a world point and its depth along f.
  bool project(const Vector3d& p, int& x, int& y, double& depth) const {
    const Vector3d d = p - centre;
    x = int(std::floor(d.dot(r) / px + size / 2.0));
    y = int(std::floor(size / 2.0 - d.dot(u) / px));
    depth = d.dot(f);
    return x >= 0 && y >= 0 && x < size && y < size;
  }
};

Camera make_camera(const Vector3d& centre, const Vector3d& f, const Vector3d& up_hint, double extent, int size) {
  Camera c;
  c.centre = centre;
  c.f = f.normalized();
  c.r = c.f.cross(up_hint).normalized();
  c.u = c.r.cross(c.f);
  c.px = extent / size;
  c.size = size;
  return c;
}

}  // namespace

FittedScene::FittedScene(std::span<const ComponentOutcome> comps, const MeshLookup& mesh) {
  std::vector<const Mesh*> prototypes;
  std::map<std::string, std::uint32_t> prototype_of;
  std::vector<EmbreeInstances::Instance> instances;
  for (std::size_t i = 0; i < comps.size(); ++i) {
    const ComponentOutcome& c = comps[i];
    if (!c.has_pose || c.status == ComponentStatus::skipped) continue;
    if (fitted_.empty()) origin_ = c.T.topRightCorner<3, 1>();
    const auto [it, fresh] = prototype_of.try_emplace(c.code, std::uint32_t(prototypes.size()));
    if (fresh) prototypes.push_back(&mesh(c.code));
    const Mesh& m = *prototypes[it->second];
    EmbreeInstances::Instance in;
    in.prototype = it->second;
    in.transform.leftCols<3>() = c.T.topLeftCorner<3, 3>();
    in.transform.col(3) = c.T.topRightCorner<3, 1>() - origin_;
    instances.push_back(in);
    Fitted f{i, c.status == ComponentStatus::placed, Vector3d::Constant(INFINITY), Vector3d::Constant(-INFINITY)};
    const auto [lo, hi] = m.local_bounds();
    for (int k = 0; k < 8; ++k) {  // the corners of the template's box, placed
      const Vector3d corner(k & 1 ? hi.x() : lo.x(), k & 2 ? hi.y() : lo.y(), k & 4 ? hi.z() : lo.z());
      const Vector3d p = in.transform.leftCols<3>() * (m.origin + corner) + in.transform.col(3);
      f.lo = f.lo.cwiseMin(p), f.hi = f.hi.cwiseMax(p);
    }
    fitted_.push_back(f);
  }
  if (!instances.empty()) scene_ = std::make_unique<EmbreeInstances>(prototypes, instances, "fitted components");
}

namespace {

// Rays through the crop only: from its front face (the camera's centre less half the crop's
// diagonal) to its back, in the scene's frame.
std::vector<unsigned char> render(const Camera& cam, const std::vector<Vector3d>& pts, const FittedScene& scene,
                                  const Vector3d& frame_origin, double crop_half, const ComponentViewSettings& s) {
  const int n = cam.size;
  std::vector<unsigned char> rgb(std::size_t(n) * std::size_t(n) * 3, 250);
  std::vector<double> depth(std::size_t(n) * std::size_t(n), std::numeric_limits<double>::infinity());
  for (const auto& p : pts) {
    int x = 0, y = 0;
    double d = 0;
    if (cam.project(p, x, y, d)) depth[std::size_t(y) * std::size_t(n) + std::size_t(x)] = std::min(depth[std::size_t(y) * std::size_t(n) + std::size_t(x)], d);
  }
  double dlo = INFINITY, dhi = -INFINITY;
  for (double d : depth)
    if (std::isfinite(d)) dlo = std::min(dlo, d), dhi = std::max(dhi, d);
  for (std::size_t k = 0; k < depth.size(); ++k)
    if (std::isfinite(depth[k])) {
      const double t = dhi > dlo ? (depth[k] - dlo) / (dhi - dlo) : 0;
      rgb[3 * k] = rgb[3 * k + 1] = rgb[3 * k + 2] = (unsigned char)std::lround(40 + 150 * t);  // near dark
    }
  if (!scene.scene()) return rgb;
  // Rays only at the pixels under a fitted template's screen box (the crop's own template covers
  // about a third of the picture), in the scene's frame.
  const Vector3d centre = cam.centre + frame_origin - scene.origin();
  std::vector<char> under(std::size_t(n) * std::size_t(n), 0);
  for (const FittedScene::Fitted& f : scene.fitted()) {
    double xlo = INFINITY, xhi = -INFINITY, ylo = INFINITY, yhi = -INFINITY;
    for (int k = 0; k < 8; ++k) {
      const Vector3d d = f.corner(k) - centre;
      const double x = d.dot(cam.r) / cam.px + n / 2.0, y = n / 2.0 - d.dot(cam.u) / cam.px;
      xlo = std::min(xlo, x), xhi = std::max(xhi, x), ylo = std::min(ylo, y), yhi = std::max(yhi, y);
    }
    if (xhi < 0 || yhi < 0 || xlo >= n || ylo >= n) continue;
    for (int y = std::max(0, int(ylo)); y <= std::min(n - 1, int(yhi)); ++y)
      for (int x = std::max(0, int(xlo)); x <= std::min(n - 1, int(xhi)); ++x) under[std::size_t(y) * std::size_t(n) + std::size_t(x)] = 1;
  }
  std::vector<Ray> rays;
  std::vector<std::size_t> at;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const std::size_t k = std::size_t(y) * std::size_t(n) + std::size_t(x);
      if (!under[k]) continue;
      Ray& ray = rays.emplace_back();
      const Vector3d o = centre + cam.r * ((x + 0.5 - n / 2.0) * cam.px) + cam.u * ((n / 2.0 - y - 0.5) * cam.px) - cam.f * kRayBackoffM;
      ray.origin = o.cast<float>();
      ray.direction = cam.f.cast<float>();
      ray.tnear = float(kRayBackoffM - crop_half);
      ray.tfar = float(kRayBackoffM + crop_half);
      at.push_back(k);
    }
  // On this thread, as one coherent stream: the views themselves run in parallel.
  std::vector<RayHit> some(rays.size()), hits(under.size());
  scene.scene()->intersect_coherent(rays, some);
  for (std::size_t i = 0; i < at.size(); ++i) hits[at[i]] = some[i];
  const Vector3d light = (-cam.f + 0.5 * cam.u + 0.3 * cam.r).normalized();
  const double col[2][3] = {{0.95, 0.2, 0.15}, {0.2, 0.8, 0.25}};
  for (std::size_t k = 0; k < hits.size(); ++k) {
    if (!hits[k].hit) continue;
    const double* c = col[scene.placed(hits[k]) ? 1 : 0];
    const double lit = 0.35 + 0.65 * std::abs(hits[k].normal.cast<double>().dot(light));
    for (int ch = 0; ch < 3; ++ch)
      rgb[3 * k + std::size_t(ch)] = (unsigned char)std::lround(
          (1 - s.overlay_alpha) * rgb[3 * k + std::size_t(ch)] + s.overlay_alpha * std::clamp(255 * lit * c[ch], 0.0, 255.0));
  }
  return rgb;
}

void scale_bar(std::vector<unsigned char>& rgb, const Camera& cam) {
  RgbImage im{cam.size, cam.size, rgb};
  const int len = int(std::lround(kScaleBarM / cam.px)), x0 = 8, y0 = cam.size - 10;
  draw_line(im, x0, y0, x0 + len, y0, {0, 0, 0}, 2);
  draw_text(im, x0, y0 - 5, "10 cm", {0, 0, 0}, 0.4);
}

}  // namespace

CloudColumns::CloudColumns(const Cloud& scan, double cell) : cell_(cell) {
  const auto [lo, hi] = scan.bounds();
  lo_ = lo;
  nx_ = std::max(1, int(std::ceil((hi.x() - lo.x()) / cell)) + 1);
  ny_ = std::max(1, int(std::ceil((hi.y() - lo.y()) / cell)) + 1);
  std::vector<std::size_t> count(std::size_t(nx_) * std::size_t(ny_) + 1, 0);
  std::vector<std::uint32_t> col(scan.size());
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const Vector3d p = scan.point(i);
    col[i] = std::uint32_t(column(p.y(), 1) * nx_ + column(p.x(), 0));
    ++count[col[i] + 1];
  }
  for (std::size_t c = 1; c < count.size(); ++c) count[c] += count[c - 1];
  start_ = count;
  order_.resize(scan.size());
  for (std::size_t i = 0; i < scan.size(); ++i) order_[count[col[i]]++] = std::uint32_t(i);  // index order within a column
}

int CloudColumns::column(double v, int axis) const {
  const int n = axis == 0 ? nx_ : ny_;
  return std::clamp(int(std::floor((v - lo_(axis)) / cell_)), 0, n - 1);
}

ComponentViews render_component_views(const Cloud& scan, const ComponentOutcome& c, const Mesh& tmpl, const FittedScene& scene,
                                      const ComponentViewSettings& s, const CloudColumns* columns) {
  ComponentViews v;
  if (!c.has_pose || tmpl.faces.empty()) return v;
  const Vector3d origin = c.T.topRightCorner<3, 1>();
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(INFINITY), hi = -lo;  // the fitted template's box, about `origin`
  for (std::size_t i = 0; i < tmpl.vertices.size(); ++i) {
    const Eigen::Vector3f p = (c.T.topLeftCorner<3, 3>() * tmpl.vertex(i)).cast<float>();
    lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  }
  const Vector3d size = (hi - lo).cast<double>();
  const double grow = s.margin_fraction * size.maxCoeff();
  const Vector3d clo = lo.cast<double>() - Vector3d::Constant(grow), chi = hi.cast<double>() + Vector3d::Constant(grow);
  std::vector<Vector3d> pts;
  const Vector3d shift = scan.origin - origin;
  auto take = [&](std::size_t i) {
    const Vector3d q = shift + scan.points[i].cast<double>();
    if ((q.array() >= clo.array()).all() && (q.array() <= chi.array()).all()) pts.push_back(q);
  };
  if (columns) columns->visit(clo + origin, chi + origin, take);
  else
    for (std::size_t i = 0; i < scan.size(); ++i) take(i);
  v.crop_points = pts.size();
  const Vector3d centre = 0.5 * (clo + chi);
  const double extent = (chi - clo).maxCoeff();
  Vector3d facing = fit_rotation(c).col(0);
  facing.z() = 0;
  if (facing.norm() < 1e-6) facing = Vector3d::UnitX();
  const Camera front = make_camera(centre, -facing, Vector3d::UnitZ(), extent, s.size_px);
  const Camera top = make_camera(centre, -Vector3d::UnitZ(), facing, extent, s.size_px);
  const double half = 0.5 * (chi - clo).norm();
  v.front = render(front, pts, scene, origin, half, s);
  v.top = render(top, pts, scene, origin, half, s);
  scale_bar(v.front, front);
  scale_bar(v.top, top);
  return v;
}

}  // namespace jishou
