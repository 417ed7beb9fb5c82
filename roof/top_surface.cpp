// Top surface grid and the roof region.
#include "roof/top_surface.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>

#include <fmt/format.h>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

namespace jishou {

namespace {
constexpr double kRoughTop = 0.1;          // a top this far off its 3×3 neighbourhood's plane is rough (m)
constexpr double kVegetationWidth = 1.0;   // rough blobs wider than this are crowns, not ridges or beasts (m)
// A crown that a survey sees into: a cell whose points below its top layer, more than
// kAboveGround over the ground, fill at least kMinFilledSlices of its kSlice-thick height slices
// is see-through. A wall, a column or a window reveal fills them too but is thin; the band under
// an eave (its underside and the floor: two layers) does not fill them; so see-through blobs wider
// than kSeeThroughWidth are crowns.
constexpr double kSlice = 0.25, kAboveGround = 0.5;  // m
constexpr int kMinFilledSlices = 6;
constexpr double kSeeThroughWidth = 2.0;   // m

// How far each cell's top lies off the least-squares plane of its 3×3 neighbourhood's tops (NaN
// where fewer than 5 of them are set).
std::vector<float> top_roughness(const TopSurface& t) {
  std::vector<float> out(t.top.size(), std::numeric_limits<float>::quiet_NaN());
  for (int j = 0; j < t.ny; ++j)
    for (int i = 0; i < t.nx; ++i) {
      const float zc = t.top[std::size_t(j * t.nx + i)];
      if (!std::isfinite(zc)) continue;
      Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      int n = 0;
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int a = i + di, c = j + dj;
          if (a < 0 || c < 0 || a >= t.nx || c >= t.ny) continue;
          const float z = t.top[std::size_t(c * t.nx + a)];
          if (!std::isfinite(z)) continue;
          const Eigen::Vector3d row(1.0, di, dj);
          A += row * row.transpose(), b += row * double(z - zc), ++n;
        }
      if (n < 5) continue;
      const Eigen::Vector3d x = A.ldlt().solve(b);
      out[std::size_t(j * t.nx + i)] = float(std::abs(x(0)));
    }
  return out;
}

// Per cell: whether its points under the top layer fill kMinFilledSlices height slices.
std::vector<std::uint8_t> see_through(const TopSurface& t) {
  std::vector<std::vector<std::uint32_t>> slices(t.top.size());
  for (std::size_t i = 0; i < t.points.size(); ++i) {
    const Eigen::Vector3d& p = t.points[i];
    if (t.in_top[i] || p.z() < t.ground_z + kAboveGround) continue;
    auto& v = slices[std::size_t(t.cell_of(p))];
    const auto k = std::uint32_t(std::floor((p.z() - t.ground_z) / kSlice));
    if (std::find(v.begin(), v.end(), k) == v.end()) v.push_back(k);
  }
  std::vector<std::uint8_t> out(t.top.size(), 0);
  for (std::size_t c = 0; c < out.size(); ++c) out[c] = slices[c].size() >= std::size_t(kMinFilledSlices) ? 1 : 0;
  return out;
}

// The blobs of a cell mask wider than `width` (m): what survives an erosion to half that width,
// grown back by one cell more than it shrank.
cv::Mat wide_blobs(const cv::Mat& mask, double width, double cell) {
  const int r = std::max(1, int(std::ceil(0.5 * width / cell)));
  const cv::Mat shrink = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1));
  const cv::Mat grow = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 3, 2 * r + 3));
  cv::Mat core, blobs;
  cv::erode(mask, core, shrink);
  cv::dilate(core, blobs, grow);
  return blobs;
}

}  // namespace

std::vector<std::uint8_t> vegetation_cells(const TopSurface& t) {
  std::vector<std::uint8_t> veg(t.top.size(), 0);
  if (t.nx < 3 || t.ny < 3) return veg;
  const std::vector<float> rough = top_roughness(t);
  cv::Mat mask(t.ny, t.nx, CV_8U, cv::Scalar(0));
  for (int c = 0; c < int(rough.size()); ++c)
    if (std::isfinite(rough[std::size_t(c)]) && rough[std::size_t(c)] > kRoughTop) mask.at<std::uint8_t>(c / t.nx, c % t.nx) = 255;
  // A blob of rough tops wider than the vegetation width is a crown (a ridge, its beasts or a wen
  // shou are narrower); so is a wide see-through blob.
  const std::vector<std::uint8_t> open = see_through(t);
  cv::Mat open_mask(t.ny, t.nx, CV_8U, cv::Scalar(0));
  for (int c = 0; c < int(open.size()); ++c)
    if (open[std::size_t(c)]) open_mask.at<std::uint8_t>(c / t.nx, c % t.nx) = 255;
  const cv::Mat crown = wide_blobs(mask, kVegetationWidth, t.cell), seen_into = wide_blobs(open_mask, kSeeThroughWidth, t.cell);
  for (int c = 0; c < int(veg.size()); ++c)
    veg[std::size_t(c)] = crown.at<std::uint8_t>(c / t.nx, c % t.nx) || seen_into.at<std::uint8_t>(c / t.nx, c % t.nx) ? 1 : 0;
  return veg;
}

int TopSurface::cell_of(const Eigen::Vector3d& p) const {
  const int i = int(std::floor((p.x() - x0) / cell)), j = int(std::floor((p.y() - y0) / cell));
  if (i < 0 || j < 0 || i >= nx || j >= ny) return -1;
  return j * nx + i;
}

TopSurface top_surface(const Cloud& cloud, double cell, double top_layer) {
  TopSurface t;
  t.cell = cell;
  if (cloud.empty()) return t;
  const auto [lo, hi] = cloud.bounds();
  t.origin = 0.5 * (lo + hi);
  t.points.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) t.points.push_back(cloud.point(i) - t.origin);
  const Eigen::Vector3d llo = lo - t.origin, lhi = hi - t.origin;
  t.x0 = llo.x();
  t.y0 = llo.y();
  t.nx = std::max(1, int(std::ceil((lhi.x() - llo.x()) / cell)) + 1);
  t.ny = std::max(1, int(std::ceil((lhi.y() - llo.y()) / cell)) + 1);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> first(std::size_t(t.nx) * std::size_t(t.ny), -std::numeric_limits<float>::infinity());
  std::vector<float> second = first;
  for (const auto& p : t.points) {
    const int c = t.cell_of(p);
    const auto z = float(p.z());
    auto& a = first[std::size_t(c)];
    auto& b = second[std::size_t(c)];
    if (z > a) b = a, a = z;
    else if (z > b) b = z;
  }
  t.top.assign(first.size(), nan);
  for (std::size_t c = 0; c < first.size(); ++c)
    if (std::isfinite(second[c])) t.top[c] = second[c];
    else if (std::isfinite(first[c])) t.top[c] = first[c];
  t.in_top.assign(t.points.size(), 0);
  std::vector<double> zs;
  zs.reserve(t.points.size());
  for (std::size_t i = 0; i < t.points.size(); ++i) {
    const double top_z = t.top[std::size_t(t.cell_of(t.points[i]))];
    t.in_top[i] = t.points[i].z() >= top_z - top_layer ? 1 : 0;
    zs.push_back(t.points[i].z());
  }
  const auto k = std::size_t(0.01 * double(zs.size() - 1));
  std::nth_element(zs.begin(), zs.begin() + std::ptrdiff_t(k), zs.end());
  t.ground_z = zs[k];
  return t;
}

RoofRegion roof_region(const TopSurface& t, double min_height, double min_area) {
  RoofRegion r;
  if (t.points.empty()) {
    r.reason = "the cloud has no points";
    return r;
  }
  const double cell_area = t.cell * t.cell;
  std::vector<int> label(t.top.size(), -1);
  std::vector<int> best;
  double highest = -std::numeric_limits<double>::infinity();
  for (float z : t.top)
    if (std::isfinite(z)) highest = std::max(highest, double(z) - t.ground_z);
  const std::vector<std::uint8_t> veg = vegetation_cells(t);
  auto high = [&](int c) {
    return std::isfinite(t.top[std::size_t(c)]) && t.top[std::size_t(c)] - t.ground_z >= min_height && !veg[std::size_t(c)];
  };
  int next = 0;
  for (int c0 = 0; c0 < int(t.top.size()); ++c0) {
    if (label[std::size_t(c0)] >= 0 || !high(c0)) continue;
    std::vector<int> comp;
    std::deque<int> queue{c0};
    label[std::size_t(c0)] = next;
    while (!queue.empty()) {
      const int c = queue.front();
      queue.pop_front();
      comp.push_back(c);
      const int i = c % t.nx, j = c / t.nx;
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int a = i + di, b = j + dj;
          if (a < 0 || b < 0 || a >= t.nx || b >= t.ny) continue;
          const int n = b * t.nx + a;
          if (label[std::size_t(n)] < 0 && high(n)) label[std::size_t(n)] = next, queue.push_back(n);
        }
    }
    if (comp.size() > best.size()) best = std::move(comp);
    ++next;
  }
  const double area = double(best.size()) * cell_area;
  if (best.empty()) {
    r.reason = fmt::format("every top lies within {:.1f} m of the ground (highest {:.2f} m): a ground plane or low clutter",
                           min_height, std::max(0.0, highest));
    return r;
  }
  if (area < min_area) {
    r.reason = fmt::format("the largest top standing {:.1f} m over the ground covers {:.1f} m² (a roof needs {:.0f} m²): a "
                           "wall, a pole or a statue",
                           min_height, area, min_area);
    return r;
  }
  std::sort(best.begin(), best.end());
  std::vector<std::uint8_t> in(t.top.size(), 0);
  double top_h = 0;
  for (int c : best) in[std::size_t(c)] = 1, top_h = std::max(top_h, double(t.top[std::size_t(c)]) - t.ground_z);
  for (std::size_t i = 0; i < t.points.size(); ++i)
    if (t.in_top[i] && in[std::size_t(t.cell_of(t.points[i]))]) r.top_points.push_back(t.points[i]);
  r.found = true;
  r.cells = std::move(best);
  r.area_m2 = area;
  r.height_m = top_h;
  return r;
}

}  // namespace jishou
