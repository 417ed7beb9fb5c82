#include "scheduler/outputs.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <limits>
#include <cmath>
#include <cstring>
#include <map>

#include "engine/embree_scene.hpp"
#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "scheduler/image_draw.hpp"
#include "scheduler/point_clusters.hpp"

namespace jishou {
namespace fs = std::filesystem;
using Eigen::Vector3d;

int lod_reached(double rms) {
  int best = 0;
  for (const auto& l : lod_tolerance_table())
    if (rms <= l.tolerance_m) best = std::max(best, l.lod);
  return best;
}

namespace {
constexpr double kRowLinkFactor = 2.5;  // zou shou closer than this × the median neighbour distance share a row …
constexpr double kRowLinkMinM = 0.8;    // … and at least this close (m)

// The placed zou shou in rows, one per ridge: single-linkage clusters in 3D (the upper and the
// lower eave's rows of a double-eave roof lie apart in height), named by their plan azimuth from
// the centre and their height.
std::map<std::string, std::vector<std::pair<double, Beast>>> beast_rows(const Library& lib, const std::vector<ComponentOutcome>& comps,
                                                                       const Vector3d& centre) {
  std::vector<Vector3d> at;
  std::vector<Beast> beast;
  for (const auto& c : comps) {
    if (c.status != ComponentStatus::placed) continue;
    const Entry* e = lib.find(c.code);
    if (!e || e->category != Category::zou_shou) continue;
    at.push_back(c.T.topRightCorner<3, 1>() - centre);
    beast.push_back(e->beast);
  }
  const std::size_t n = at.size();
  const double link = n > 1 ? std::max(kRowLinkMinM, kRowLinkFactor * median_neighbour_distance(at)) : kRowLinkMinM;
  int rows = 0;
  const std::vector<int> row = link_clusters(at, link, &rows);
  std::map<std::string, std::vector<std::pair<double, Beast>>> out;
  for (int r = 0; r < rows; ++r) {
    Vector3d mean = Vector3d::Zero();
    int k = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (row[i] == r) mean += at[i], ++k;
    mean /= double(k);
    const double az = std::fmod(std::atan2(mean.y(), mean.x()) * 180 / M_PI + 360, 360);
    const std::string name = fmt::format("azimuth {:03.0f}° height {:+.1f} m", az, mean.z());
    for (std::size_t i = 0; i < n; ++i)
      if (row[i] == r) out[name].push_back({at[i].head<2>().norm(), beast[i]});
  }
  return out;
}
}  // namespace

// The ridge-row rule over each row of placed zou shou (beast_rows), outer end first.
nlohmann::ordered_json ridge_check(const BuildingInput& b, const Library& lib, const std::vector<ComponentOutcome>& comps,
                                   const Vector3d& centre) {
  auto ridges = beast_rows(lib, comps, centre);
  nlohmann::ordered_json out;
  out["rule"] = "immortal first, then the row order; odd count ≤ 9 behind the immortal (10 only on DH)";
  out["grade"] = b.grade;
  out["ridges"] = nlohmann::json::array();
  nlohmann::json anomalies = nlohmann::json::array();
  for (auto& [q, items] : ridges) {
    std::sort(items.begin(), items.end(), [](const auto& x, const auto& y) { return x.first > y.first; });
    std::vector<Beast> row;
    nlohmann::json names = nlohmann::json::array();
    for (const auto& it : items) {
      row.push_back(it.second);
      names.push_back(std::string(to_string(it.second)));
    }
    RuleCheck rc = check_ridge_row(b.roof_type, row);
    const int behind = int(row.size()) - (!row.empty() && row[0] == Beast::immortal ? 1 : 0);
    if (b.grade >= 0 && behind != b.grade) {
      rc.ok = false;
      rc.reasons.push_back(fmt::format("{} beasts behind the immortal, building.toml grade says {}", behind, b.grade));
    }
    for (const auto& r : rc.reasons) anomalies.push_back(fmt::format("ridge {}: {}", q, r));
    out["ridges"].push_back({{"ridge", q}, {"beasts", names}, {"ok", rc.ok}, {"reasons", rc.reasons}});
  }
  out["anomalies"] = anomalies;
  out["ok"] = anomalies.empty();
  return out;
}


// ---- preview -------------------------------------------------------------------------------------

namespace {

constexpr double kPreviewAzimuthDeg = -60, kPreviewElevationDeg = 40;  // the oblique view
constexpr double kPreviewMargin = 1.04;            // the scan's box fills the image but for this margin
constexpr std::size_t kPreviewMaxPoints = 400000;  // every k-th scan point drawn, at most about this many
constexpr double kDepthSlackM = 0.03;              // a template in front of the points by more than this hides them
constexpr int kTitleBand = 34, kLegendWidth = 190;  // px

const Rgb kPlacedRgb{64, 200, 80}, kRejectedRgb{230, 60, 50}, kSkippedRgb{240, 160, 0};

// The oblique orthographic view of the scan's box.
struct PreviewView {
  Vector3d centre, f, r, u;
  double px = 1, cx = 0, cy = 0;
  int W = 1, H = 1;
  bool project(const Vector3d& p, int& x, int& y, float& depth) const {
    const Vector3d d = p - centre;
    x = int(std::floor((d.dot(r) - cx) / px + W / 2.0));
    y = int(std::floor(H / 2.0 - (d.dot(u) - cy) / px));
    depth = float(d.dot(f));
    return x >= 0 && y >= 0 && x < W && y < H;
  }
};

PreviewView preview_view(const Vector3d& blo, const Vector3d& bhi, int W, int H) {
  PreviewView v;
  v.W = W, v.H = H;
  v.centre = 0.5 * (blo + bhi);
  const double az = kPreviewAzimuthDeg * M_PI / 180, el = kPreviewElevationDeg * M_PI / 180;
  v.f = -Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  v.r = v.f.cross(Vector3d::UnitZ()).normalized(), v.u = v.r.cross(v.f);
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  for (int i = 0; i < 8; ++i) {
    const Vector3d c((i & 1) ? bhi.x() : blo.x(), (i & 2) ? bhi.y() : blo.y(), (i & 4) ? bhi.z() : blo.z());
    const Vector3d d = c - v.centre;
    xmin = std::min(xmin, d.dot(v.r)), xmax = std::max(xmax, d.dot(v.r));
    ymin = std::min(ymin, d.dot(v.u)), ymax = std::max(ymax, d.dot(v.u));
  }
  // The title band on top and the legend on the right stay clear of the drawing.
  v.px = kPreviewMargin * std::max((xmax - xmin) / (W - kLegendWidth), (ymax - ymin) / (H - kTitleBand));
  v.cx = 0.5 * (xmin + xmax) + 0.5 * kLegendWidth * v.px, v.cy = 0.5 * (ymin + ymax) + 0.5 * kTitleBand * v.px;
  return v;
}

// The pixels (row-major indices, ascending) under the screen boxes of the fitted templates' boxes.
std::vector<std::size_t> covered_pixels(const FittedScene& fs, const PreviewView& v) {
  const Vector3d shift = fs.origin() - v.centre;
  std::vector<char> mask(std::size_t(v.W) * std::size_t(v.H), 0);
  for (const FittedScene::Fitted& f : fs.fitted()) {
    Eigen::Vector2i lo = Eigen::Vector2i::Constant(std::numeric_limits<int>::max()), hi = -lo;
    for (int k = 0; k < 8; ++k) {
      const Vector3d d = f.corner(k) + shift;
      const Eigen::Vector2i at(int(std::floor((d.dot(v.r) - v.cx) / v.px + v.W / 2.0)),
                               int(std::floor(v.H / 2.0 - (d.dot(v.u) - v.cy) / v.px)));
      lo = lo.cwiseMin(at), hi = hi.cwiseMax(at);
    }
    for (int y = std::max(0, lo.y() - 1); y <= std::min(v.H - 1, hi.y() + 1); ++y)
      for (int x = std::max(0, lo.x() - 1); x <= std::min(v.W - 1, hi.x() + 1); ++x) mask[std::size_t(y) * std::size_t(v.W) + std::size_t(x)] = 1;
  }
  std::vector<std::size_t> out;
  for (std::size_t k = 0; k < mask.size(); ++k)
    if (mask[k]) out.push_back(k);
  return out;
}

void draw_scan_and_fits(std::vector<unsigned char>& rgb, const PreviewView& v, const Cloud& scan, const FittedScene& fs,
                        double zlo, double zrange) {
  const std::size_t n = std::size_t(v.W) * std::size_t(v.H);
  std::vector<float> depth(n, std::numeric_limits<float>::infinity()), shade(n, 0);
  const std::size_t step = std::max<std::size_t>(1, scan.size() / kPreviewMaxPoints);
  for (std::size_t i = 0; i < scan.size(); i += step) {
    const Vector3d p = scan.point(i);
    int x = 0, y = 0;
    float z = 0;
    if (!v.project(p, x, y, z)) continue;
    const std::size_t k = std::size_t(y) * std::size_t(v.W) + std::size_t(x);
    if (z < depth[k]) depth[k] = z, shade[k] = float(0.35 + 0.5 * (p.z() - zlo) / zrange);
  }
  std::vector<RayHit> hits(n);
  if (fs.scene()) {
    // Rays only where a template can be: the pixels under each face's screen box (a roof's
    // components cover a few per cent of the image), in the scene's frame.
    const std::vector<std::size_t> pixels = covered_pixels(fs, v);
    const Vector3d shift = v.centre - fs.origin();
    std::vector<Ray> rays(pixels.size());
    for (std::size_t i = 0; i < pixels.size(); ++i) {
      const int x = int(pixels[i] % std::size_t(v.W)), y = int(pixels[i] / std::size_t(v.W));
      const double sx = (x + 0.5 - v.W / 2.0) * v.px + v.cx, sy = (v.H / 2.0 - y - 0.5) * v.px + v.cy;
      rays[i].origin = (shift + v.r * sx + v.u * sy - v.f * 1000.0).cast<float>();
      rays[i].direction = v.f.cast<float>();
    }
    std::vector<RayHit> some(rays.size());
    fs.scene()->intersect(rays, some);
    for (std::size_t i = 0; i < pixels.size(); ++i) hits[pixels[i]] = some[i];
  }
  const Vector3d light = Vector3d(0.3, -0.5, 0.8).normalized();
  for (std::size_t k = 0; k < n; ++k) {
    unsigned char* p = &rgb[3 * k];
    if (hits[k].hit && double(hits[k].t) - 1000.0 <= double(depth[k]) + kDepthSlackM) {
      const double lit = 0.3 + 0.7 * std::abs(hits[k].normal.cast<double>().dot(light));
      const Rgb& col = fs.placed(hits[k]) ? kPlacedRgb : kRejectedRgb;
      for (int c = 0; c < 3; ++c) p[c] = (unsigned char)std::clamp(lit * 1.15 * col[std::size_t(c)], 0.0, 255.0);
    } else if (std::isfinite(depth[k])) {
      p[0] = p[1] = p[2] = (unsigned char)std::clamp(255.0 * shade[k], 0.0, 255.0);
    }
  }
}

// A scale bar of a round length (1, 2 or 5 × 10^k m) near a fifth of the drawing's width.
void draw_scale_bar(RgbImage im, const PreviewView& v) {
  const double want = 0.2 * (v.W - kLegendWidth) * v.px;
  double len = std::pow(10.0, std::floor(std::log10(want)));
  for (double k : {5.0, 2.0})
    if (k * len <= want) {
      len *= k;
      break;
    }
  const int px = int(std::lround(len / v.px)), x0 = 16, y0 = v.H - 18;
  draw_line(im, x0, y0, x0 + px, y0, {20, 20, 20}, 3);
  draw_line(im, x0, y0 - 6, x0, y0 + 4, {20, 20, 20}, 2);
  draw_line(im, x0 + px, y0 - 6, x0 + px, y0 + 4, {20, 20, 20}, 2);
  draw_text(im, x0, y0 - 10, len >= 1 ? fmt::format("{:g} m", len) : fmt::format("{:g} cm", 100 * len), {20, 20, 20}, 0.5);
}

void draw_legend(RgbImage im, const std::vector<ComponentOutcome>& comps) {
  int n[3] = {0, 0, 0};
  for (const auto& c : comps) ++n[c.status == ComponentStatus::placed ? 0 : c.status == ComponentStatus::rejected ? 1 : 2];
  const int x0 = im.width - kLegendWidth + 10, y0 = kTitleBand + 14;
  fill_box(im, x0 - 6, y0 - 8, im.width - 6, y0 + 96, {255, 255, 255}, 0.85);
  outline_box(im, x0 - 6, y0 - 8, im.width - 6, y0 + 96, {160, 160, 160});
  const std::pair<Rgb, std::string> rows[] = {{kPlacedRgb, fmt::format("placed ({})", n[0])},
                                              {kRejectedRgb, fmt::format("rejected ({})", n[1])},
                                              {kSkippedRgb, fmt::format("skipped ({})", n[2])},
                                              {{150, 150, 150}, "scan points"}};
  for (int i = 0; i < 4; ++i) {
    const int y = y0 + 22 * i;
    fill_box(im, x0, y, x0 + 16, y + 14, rows[i].first);
    draw_text(im, x0 + 24, y + 12, rows[i].second, {20, 20, 20}, 0.5);
  }
}

}  // namespace

std::vector<unsigned char> render_preview(const Cloud& scan, const std::vector<ComponentOutcome>& comps,
                                          const MeshLookup& mesh, int W, int H, const PreviewLabels& labels) {
  return render_preview(scan, comps, FittedScene(comps, mesh), W, H, labels);
}

std::vector<unsigned char> render_preview(const Cloud& scan, const std::vector<ComponentOutcome>& comps, const FittedScene& fitted,
                                          int W, int H, const PreviewLabels& labels) {
  std::vector<unsigned char> rgb(std::size_t(W) * std::size_t(H) * 3, 255);
  if (scan.empty()) return rgb;
  const auto [llo, lhi] = scan.bounds();
  const Vector3d blo = llo, bhi = lhi;
  const PreviewView v = preview_view(blo, bhi, W, H);
  draw_scan_and_fits(rgb, v, scan, fitted, blo.z(), std::max(1e-6, bhi.z() - blo.z()));
  RgbImage im{W, H, rgb};
  for (const auto& [centre, text, status] : labels.marks) {
    int x = 0, y = 0;
    float depth = 0;
    if (!v.project(centre, x, y, depth)) continue;
    if (status == ComponentStatus::skipped) outline_box(im, x - 5, y - 5, x + 5, y + 5, kSkippedRgb, 2);
    if (!text.empty()) draw_text(im, x + 7, y - 7, text, {10, 10, 10}, 0.42);
  }
  fill_box(im, 0, 0, W, kTitleBand, {245, 245, 245});
  draw_text(im, 10, 23, labels.title, {10, 10, 10}, 0.65, 1);
  draw_legend(im, comps);
  draw_scale_bar(im, v);
  return rgb;
}


}  // namespace jishou
