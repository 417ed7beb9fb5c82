#include "detection/photo_regions.hpp"

#include <fmt/format.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <numeric>
#include <set>
#include <tuple>

#include "engine/kdtree.hpp"
#include "library/error.hpp"

namespace jishou {
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

struct Hit {
  std::uint32_t point;
  float x, y;   // pixel
  float depth;  // along the optical axis (m)
};

struct Rect {
  double x0, y0, x1, y1;
  bool contains(double x, double y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
};

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(m), v.end());
  return v[m];
}

// The visible, clustered points of one box (see the header).
BoxRegion region_of_box(const Cloud& cloud, const Vector3d& cam_centre, double focal, const Rect& r,
                        const std::vector<Hit>& hits, const PhotoRegionSettings& st) {
  BoxRegion out;
  out.frustum_points = hits.size();
  if (hits.size() < st.min_points) {
    out.reason = fmt::format("only {} cloud points project into the box", hits.size());
    return out;
  }
  // Depth buffer over the box: cells of equal size, about points_per_cell points each.
  const double bw = r.x1 - r.x0, bh = r.y1 - r.y0, longer = std::max(bw, bh);
  const int g = std::clamp(int(std::lround(std::sqrt(double(hits.size()) / st.points_per_cell))), 4, std::max(4, st.depth_cells));
  const double cell = longer / g;
  const int gx = std::max(1, int(std::ceil(bw / cell))), gy = std::max(1, int(std::ceil(bh / cell)));
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> zmin(std::size_t(gx * gy), inf), zdil(std::size_t(gx * gy), inf);
  auto cell_of = [&](const Hit& h) {
    const int cx = std::clamp(int((h.x - r.x0) / cell), 0, gx - 1), cy = std::clamp(int((h.y - r.y0) / cell), 0, gy - 1);
    return cy * gx + cx;
  };
  for (const Hit& h : hits) {
    float& z = zmin[std::size_t(cell_of(h))];
    z = std::min(z, h.depth);
  }
  for (int y = 0; y < gy; ++y)
    for (int x = 0; x < gx; ++x) {
      float m = inf;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx >= 0 && yy >= 0 && xx < gx && yy < gy) m = std::min(m, zmin[std::size_t(yy * gx + xx)]);
        }
      zdil[std::size_t(y * gx + x)] = m;
    }
  std::vector<const Hit*> visible;
  for (const Hit& h : hits)
    if (double(h.depth) <= double(zdil[std::size_t(cell_of(h))]) * (1 + st.depth_tolerance) + 0.005) visible.push_back(&h);
  out.visible_points = visible.size();
  if (visible.size() < st.min_points) {
    out.reason = fmt::format("only {} visible cloud points in the box", visible.size());
    return out;
  }
  // The object's depth: the visible points near the box centre; its size from the box.
  const double mx = 0.5 * (r.x0 + r.x1), my = 0.5 * (r.y0 + r.y1);
  std::vector<double> central, all;
  for (const Hit* h : visible) {
    all.push_back(h->depth);
    if (std::abs(h->x - mx) <= 0.25 * bw && std::abs(h->y - my) <= 0.25 * bh) central.push_back(h->depth);
  }
  const double dc = central.empty() ? median(all) : median(central);
  const double size_m = longer * dc / focal;
  std::vector<Eigen::Vector3f> pts;
  std::vector<char> is_central;
  for (const Hit* h : visible)
    if (std::abs(double(h->depth) - dc) <= st.depth_band * size_m) {
      pts.push_back(cloud.points[h->point]);
      is_central.push_back(std::abs(h->x - mx) <= 0.25 * bw && std::abs(h->y - my) <= 0.25 * bh);
    }
  if (pts.size() < st.min_points) {
    out.reason = fmt::format("only {} visible points near the object's depth", pts.size());
    return out;
  }
  // Connected components at the link distance (median neighbour spacing × link_factor).
  const KdTree tree(pts);
  std::vector<double> nn;
  const std::size_t step = std::max<std::size_t>(1, pts.size() / 1000);
  std::uint32_t idx[2];
  float sq[2];
  for (std::size_t i = 0; i < pts.size(); i += step)
    if (tree.knn(pts[i], 2, idx, sq) == 2) nn.push_back(std::sqrt(double(sq[1])));
  // Thin parts of a component are sampled sparser than its body: the link also grows with the
  // object's size, so that they stay attached (background is already cut by the depth band).
  const float link = float(std::max({1e-4, st.link_factor * median(nn), st.link_size_fraction * size_m}));
  std::vector<int> label(pts.size(), -1);
  std::vector<std::size_t> comp_size, comp_central;
  std::vector<std::uint32_t> stack, found;
  std::vector<float> fsq;
  for (std::size_t s = 0; s < pts.size(); ++s) {
    if (label[s] >= 0) continue;
    const int c = int(comp_size.size());
    comp_size.push_back(0);
    comp_central.push_back(0);
    label[s] = c;
    stack.assign(1, std::uint32_t(s));
    while (!stack.empty()) {
      const std::uint32_t p = stack.back();
      stack.pop_back();
      ++comp_size[std::size_t(c)];
      comp_central[std::size_t(c)] += is_central[p] ? 1 : 0;
      tree.radius(pts[p], link, found, fsq);
      for (std::uint32_t q : found)
        if (label[q] < 0) label[q] = c, stack.push_back(q);
    }
  }
  // The largest component holding a central point (the largest of all when none does).
  const bool any_central = std::any_of(comp_central.begin(), comp_central.end(), [](std::size_t n) { return n > 0; });
  int best = -1;
  for (std::size_t c = 0; c < comp_size.size(); ++c)
    if ((!any_central || comp_central[c] > 0) && (best < 0 || comp_size[c] > comp_size[std::size_t(best)])) best = int(c);
  if (comp_size[std::size_t(best)] < st.min_points) {
    out.reason = fmt::format("the largest cluster has only {} points", comp_size[std::size_t(best)]);
    return out;
  }
  // With it, the other clusters in the box's centre (thin parts sampled too sparsely to link).
  const std::size_t total_central = std::accumulate(comp_central.begin(), comp_central.end(), std::size_t(0));
  std::vector<char> keep(comp_size.size(), 0);
  keep[std::size_t(best)] = 1;
  for (std::size_t c = 0; c < comp_size.size(); ++c)
    if (any_central && comp_central[c] >= std::max<std::size_t>(3, total_central / 50)) keep[c] = 1;
  out.points = 0;
  for (std::size_t c = 0; c < comp_size.size(); ++c) out.points += keep[c] ? comp_size[c] : 0;
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(inf), hi = -lo;
  Vector3d sum = Vector3d::Zero();
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (keep[std::size_t(label[i])]) {
      lo = lo.cwiseMin(pts[i]);
      hi = hi.cwiseMax(pts[i]);
      sum += pts[i].cast<double>();
    }
  out.lo = cloud.origin + lo.cast<double>();
  out.hi = cloud.origin + hi.cast<double>();
  out.centroid = cloud.origin + sum / double(out.points);
  out.view = (out.centroid - cam_centre).normalized();
  out.ok = true;
  return out;
}

// The box grown behind along `view` by `fraction` × its extent across the view.
std::pair<Vector3d, Vector3d> extended(const Vector3d& lo, const Vector3d& hi, const Vector3d& view, double fraction) {
  const Vector3d ext = hi - lo;
  const double lateral = (ext - ext.dot(view.cwiseAbs()) * view.cwiseAbs()).norm();
  const Vector3d shift = view * (fraction * lateral);
  return {lo.cwiseMin(lo + shift), hi.cwiseMax(hi + shift)};
}

double volume(const Vector3d& lo, const Vector3d& hi) { return (hi - lo).cwiseMax(0.0).prod(); }

double iou(const std::pair<Vector3d, Vector3d>& a, const std::pair<Vector3d, Vector3d>& b) {
  const double inter = volume(a.first.cwiseMax(b.first), a.second.cwiseMin(b.second));
  const double uni = volume(a.first, a.second) + volume(b.first, b.second) - inter;
  return uni > 0 ? inter / uni : 0.0;
}

bool inside(const Vector3d& p, const std::pair<Vector3d, Vector3d>& b) {
  return (p.array() >= b.first.array()).all() && (p.array() <= b.second.array()).all();
}

}  // namespace

PhotoRegions photo_regions(const Cloud& cloud, const CameraSet& cams, const ImageBoxes& boxes, const PhotoRegionSettings& st) {
  PhotoRegions out;
  out.classes = boxes.classes;
  out.regions.resize(boxes.boxes.size());
  // Boxes by photo, in camera order.
  std::map<std::string, std::vector<std::size_t>> by_image;
  for (std::size_t b = 0; b < boxes.boxes.size(); ++b) {
    const ImageBox& box = boxes.boxes[b];
    if (!cams.find(box.image))
      throw DataError(fmt::format("image box {}: image '{}' is not in the camera poses", b, box.image));
    if (box.cls < 0 || std::size_t(box.cls) >= boxes.classes.size())
      throw DataError(fmt::format("image box {}: class index {} outside the {} classes", b, box.cls, boxes.classes.size()));
    by_image[box.image].push_back(b);
    out.regions[b].box = b;
  }
  std::vector<const ImagePose*> photos;
  for (const auto& im : cams.images)
    if (by_image.count(im.name)) photos.push_back(&im);
  tbb::parallel_for(std::size_t(0), photos.size(), [&](std::size_t k) {
    const ImagePose& im = *photos[k];
    const Camera& cam = cams.camera_of(im);
    const std::vector<std::size_t>& list = by_image.at(im.name);
    std::vector<Rect> rects;
    Rect all{1e300, 1e300, -1e300, -1e300};
    for (std::size_t b : list) {
      const ImageBox& box = boxes.boxes[b];
      Rect r{std::max(0.0, box.x0), std::max(0.0, box.y0), std::min(double(cam.width), box.x1), std::min(double(cam.height), box.y1)};
      rects.push_back(r);
      all = {std::min(all.x0, r.x0), std::min(all.y0, r.y0), std::max(all.x1, r.x1), std::max(all.y1, r.y1)};
    }
    // Camera frame of the cloud's local coordinates: x_cam = R·p + (R·origin + t), in double.
    const Eigen::Matrix3d R = im.R();
    const Vector3d t = R * cloud.origin + im.t;
    const double fx = cam.fx(), fy = cam.fy(), cx = cam.cx(), cy = cam.cy();
    const double margin_u = 0.5 * cam.width / fx, margin_v = 0.5 * cam.height / fy;
    std::vector<std::vector<Hit>> hits(list.size());
    for (std::size_t i = 0; i < cloud.points.size(); ++i) {
      const Vector3d c = R * cloud.points[i].cast<double>() + t;
      if (c.z() <= 1e-6) continue;
      const double u = c.x() / c.z(), v = c.y() / c.z();
      // Far outside the image the distortion polynomial may fold back: cull on the pinhole first.
      const double pu = fx * u + cx, pv = fy * v + cy;
      if (pu < all.x0 - margin_u * fx || pu > all.x1 + margin_u * fx || pv < all.y0 - margin_v * fy || pv > all.y1 + margin_v * fy)
        continue;
      const Vector2d px = cam.to_pixel(Vector2d(u, v));
      if (!all.contains(px.x(), px.y())) continue;
      for (std::size_t j = 0; j < rects.size(); ++j)
        if (rects[j].contains(px.x(), px.y()))
          hits[j].push_back({std::uint32_t(i), float(px.x()), float(px.y()), float(c.z())});
    }
    const Vector3d centre = im.centre();
    for (std::size_t j = 0; j < list.size(); ++j) {
      if (!(rects[j].x1 > rects[j].x0 && rects[j].y1 > rects[j].y0)) {
        out.regions[list[j]].reason = "the box lies outside its image";
        continue;
      }
      BoxRegion r = region_of_box(cloud, centre, 0.5 * (fx + fy), rects[j], hits[j], st);
      r.box = list[j];
      out.regions[list[j]] = std::move(r);
    }
  });

  // Merging across photos: pairs by falling IoU of the extended boxes, greedy union-find.
  std::vector<std::size_t> ok;
  for (std::size_t b = 0; b < out.regions.size(); ++b)
    if (out.regions[b].ok) ok.push_back(b);
  std::vector<std::pair<Vector3d, Vector3d>> ext(out.regions.size());
  for (std::size_t b : ok) ext[b] = extended(out.regions[b].lo, out.regions[b].hi, out.regions[b].view, st.behind_fraction);
  struct Pair {
    double iou;
    std::size_t a, b;
  };
  std::vector<Pair> pairs;
  for (std::size_t i = 0; i < ok.size(); ++i)
    for (std::size_t j = i + 1; j < ok.size(); ++j) {
      const std::size_t a = ok[i], b = ok[j];
      if (boxes.boxes[a].image == boxes.boxes[b].image) continue;
      const double v = iou(ext[a], ext[b]);
      const bool mutual = inside(out.regions[a].centroid, ext[b]) && inside(out.regions[b].centroid, ext[a]);
      if (v >= st.merge_iou || mutual) pairs.push_back({v, a, b});
    }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& x, const Pair& y) {
    return x.iou != y.iou ? x.iou > y.iou : std::tie(x.a, x.b) < std::tie(y.a, y.b);
  });
  std::vector<std::size_t> parent(out.regions.size());
  std::iota(parent.begin(), parent.end(), std::size_t(0));
  std::vector<std::set<std::string>> images(out.regions.size());
  for (std::size_t b : ok) images[b].insert(boxes.boxes[b].image);
  auto root = [&](std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const Pair& p : pairs) {
    std::size_t ra = root(p.a), rb = root(p.b);
    if (ra == rb) continue;
    bool shared = false;
    for (const auto& name : images[rb]) shared = shared || images[ra].count(name) > 0;
    if (shared) continue;  // two boxes of one photo are two objects
    if (rb < ra) std::swap(ra, rb);
    parent[rb] = ra;
    images[ra].insert(images[rb].begin(), images[rb].end());
    images[rb].clear();
  }
  std::map<std::size_t, std::vector<std::size_t>> groups;  // by root (= smallest member box index)
  for (std::size_t b : ok) groups[root(b)].push_back(b);
  const std::size_t nc = boxes.classes.size();
  for (const auto& [r, members] : groups) {
    PhotoDetection d;
    d.id = fmt::format("p{:03d}", out.detections.size());
    d.boxes = members;
    Vector3d lo = Vector3d::Constant(1e300), hi = -lo, mean_view = Vector3d::Zero();
    std::map<std::string, std::vector<double>> per_photo;
    for (std::size_t b : members) {
      const BoxRegion& reg = out.regions[b];
      lo = lo.cwiseMin(reg.lo);
      hi = hi.cwiseMax(reg.hi);
      mean_view += reg.view;
      const ImageBox& box = boxes.boxes[b];
      auto& s = per_photo[box.image];
      s.resize(nc, 0.0);
      if (box.scores.size() == nc)
        for (std::size_t c = 0; c < nc; ++c) s[c] = std::max(s[c], box.scores[c]);
      else
        s[std::size_t(box.cls)] = std::max(s[std::size_t(box.cls)], box.confidence);
    }
    d.photos = per_photo.size();
    mean_view.normalize();
    double spread = 0;
    for (std::size_t b : members) spread = std::max(spread, std::acos(std::clamp(out.regions[b].view.dot(mean_view), -1.0, 1.0)));
    if (spread * 180 / std::numbers::pi <= st.one_side_deg) std::tie(lo, hi) = extended(lo, hi, mean_view, st.behind_fraction);
    d.lo = lo;
    d.hi = hi;
    std::vector<double> fused(nc, 0.0);
    for (const auto& [name, s] : per_photo)
      for (std::size_t c = 0; c < nc; ++c) fused[c] += s[c] / double(per_photo.size());
    std::vector<int> order(nc);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return fused[std::size_t(a)] > fused[std::size_t(b)]; });
    for (int c : order) {
      const double v = fused[std::size_t(c)];
      if (v > 0 && (d.ranked.empty() || v >= st.min_alternative) && int(d.ranked.size()) < std::max(1, st.top_n))
        d.ranked.emplace_back(c, v);
    }
    out.detections.push_back(std::move(d));
  }
  return out;
}

}  // namespace jishou
