#include "synth/synth_photos.hpp"
#include "detection/image_file.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <numbers>

#include "detection/cameras.hpp"
#include "detection/image_box_io.hpp"
#include "engine/embree_scene.hpp"
#include "library/catalogue.hpp"
#include "library/error.hpp"
#include "library/random.hpp"

namespace jishou {
namespace fs = std::filesystem;
using Eigen::Vector3d;

namespace {

constexpr double kPi = std::numbers::pi;

struct View {
  Vector3d eye;        // building-local
  Eigen::Matrix3d R;   // world→camera rotation (rows: right, down, forward)
  int camera = 0;      // 0 close, 1 overview
};

View look_at(const Vector3d& eye, const Vector3d& target, int camera) {
  const Vector3d f = (target - eye).normalized();
  Vector3d right = f.cross(Vector3d::UnitZ());
  if (right.norm() < 1e-6) right = Vector3d::UnitX();
  right.normalize();
  const Vector3d down = f.cross(right);
  View v;
  v.eye = eye;
  v.R.row(0) = right.transpose();
  v.R.row(1) = down.transpose();
  v.R.row(2) = f.transpose();
  v.camera = camera;
  return v;
}


}  // namespace

SynthPhotoReport write_synth_photos(const Mesh& scene, const std::vector<SynthPhotoComponent>& comps, const Vector3d& origin,
                                    const Vector3d& extent, const SynthPhotoSettings& st, const fs::path& dir) {
  const EmbreeScene embree(scene, "synthetic building");
  std::vector<int> face_comp(scene.faces.size(), -1);
  for (std::size_t c = 0; c < comps.size(); ++c)
    for (std::uint32_t f = comps[c].face_begin; f < comps[c].face_end && f < face_comp.size(); ++f) face_comp[f] = int(c);
  // Cameras: close views (camera 3) and overview photos (camera 7, a wider lens), ids as COLMAP
  // would leave them.
  const int wc = st.width, hc = st.height, wo = st.width, ho = st.height;
  CameraSet set;
  set.cameras[3] = Camera{3, CameraModel::pinhole, wc, hc, {st.focal, st.focal, wc / 2.0, hc / 2.0}};
  const double radius_all = extent.head<2>().norm() + 1.0;
  const double ring_dist = radius_all + 14.0, ring_h = extent.z() + 10.0;
  const double fo = 0.5 * wo / (1.15 * radius_all / std::hypot(ring_dist, ring_h - 0.6 * extent.z()));
  set.cameras[7] = Camera{7, CameraModel::pinhole, wo, ho, {fo, fo, wo / 2.0, ho / 2.0}};
  std::vector<View> views;
  for (int k = 0; k < st.ring; ++k) {
    const double az = kPi / 8 + 2 * kPi * k / std::max(1, st.ring);
    views.push_back(look_at(Vector3d(ring_dist * std::cos(az), ring_dist * std::sin(az), ring_h),
                            Vector3d(0, 0, 0.6 * extent.z()), 1));
  }
  // Close views: a component seen well (≥ 30 px across, centre visible) by fewer than two of
  // them gets two more, looking across its ridge from both sides (eave pieces: from outside).
  auto sees = [&](const View& v, std::size_t c) {
    const Vector3d centre = 0.5 * (comps[c].lo + comps[c].hi);
    const Vector3d p = v.R * (centre - v.eye);
    if (p.z() < 1.0) return false;
    const double u = st.focal * p.x() / p.z() + wc / 2.0, w = st.focal * p.y() / p.z() + hc / 2.0;
    if (u < 0.05 * wc || u > 0.95 * wc || w < 0.05 * hc || w > 0.95 * hc) return false;
    if ((comps[c].hi - comps[c].lo).maxCoeff() * st.focal / p.z() < 30) return false;
    Ray ray;
    ray.origin = v.eye.cast<float>();
    ray.direction = (centre - v.eye).cast<float>();
    const RayHit h = embree.intersect(ray);
    return h.hit && h.primitive < face_comp.size() && face_comp[h.primitive] == int(c);
  };
  for (std::size_t c = 0; c < comps.size(); ++c) {
    if (comps[c].label.empty()) continue;
    int seen = 0;
    for (const View& v : views)
      if (v.camera == 0 && sees(v, c)) ++seen;
    if (seen >= 2) continue;
    const Vector3d centre = 0.5 * (comps[c].lo + comps[c].hi);
    const double size = (comps[c].hi - comps[c].lo).maxCoeff();
    const double az0 = std::atan2(comps[c].outward.y(), comps[c].outward.x());
    const bool eave = comps[c].eave;
    const double azs[2] = {eave ? az0 - 0.8 : az0 + kPi / 2, eave ? az0 + 0.8 : az0 - kPi / 2};
    const double el = eave ? 0.15 : 0.6, dist = 4.0 + 1.5 * size;
    for (double az : azs) {
      const Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      views.push_back(look_at(centre + dist * d, centre, 0));
    }
  }

  // Detector simulation: the class list of the detector, a behaviour per component.
  std::vector<std::string> classes;
  for (const auto& dc : detector_classes()) classes.push_back(dc.label);
  auto class_index = [&](const std::string& l) {
    for (std::size_t i = 0; i < classes.size(); ++i)
      if (classes[i] == l) return int(i);
    return -1;
  };
  enum class Mode { missed, normal, low, wrong };
  std::vector<Mode> mode(comps.size(), Mode::missed);
  std::vector<int> confused(comps.size(), -1);
  for (std::size_t c = 0; c < comps.size(); ++c) {
    if (class_index(comps[c].label) < 0) continue;
    CounterRng r(st.seed, 0xB0C5000 + c);
    if (r.uniform() < st.miss_rate) continue;
    const double u = r.uniform();
    mode[c] = u < st.wrong_class_rate ? Mode::wrong : u < st.wrong_class_rate + st.low_confidence_rate ? Mode::low : Mode::normal;
    // A confusable class: another zou shou for a zou shou, any other class otherwise.
    const auto dcs = detector_classes();
    const int own = class_index(comps[c].label);
    std::vector<int> others;
    for (std::size_t i = 0; i < dcs.size(); ++i)
      if (int(i) != own && (dcs[std::size_t(own)].category != Category::zou_shou || dcs[i].category == Category::zou_shou))
        others.push_back(int(i));
    confused[c] = others[r.below(others.size())];
  }

  SynthPhotoReport rep;
  ImageBoxes boxes;
  boxes.classes = classes;
  const Vector3d light = Vector3d(0.4, -0.5, 0.77).normalized();
  fs::create_directories(dir / "images");
  std::vector<std::vector<int>> roof_pixels(views.size());
  std::vector<int> ids_of_view;
  for (std::size_t k = 0; k < views.size(); ++k) {
    const View& v = views[k];
    const Camera& cam = set.cameras.at(v.camera == 0 ? 3 : 7);
    const int W = cam.width, H = cam.height;
    std::vector<Ray> rays(std::size_t(W) * std::size_t(H));
    const Eigen::Matrix3d Rt = v.R.transpose();
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        Ray& r = rays[std::size_t(y) * std::size_t(W) + std::size_t(x)];
        r.origin = v.eye.cast<float>();
        r.direction = (Rt * Vector3d((x + 0.5 - cam.cx()) / cam.fx(), (y + 0.5 - cam.cy()) / cam.fy(), 1.0)).cast<float>();
        r.tnear = 0.05f;
      }
    std::vector<RayHit> hits(rays.size());
    embree.intersect(rays, hits);
    std::vector<unsigned char> rgb(rays.size() * 3);
    std::vector<int> comp_px(rays.size(), -1);
    for (std::size_t i = 0; i < rays.size(); ++i) {
      double col[3];
      if (!hits[i].hit) {
        const double up = std::clamp(-double(rays[i].direction.z()) / rays[i].direction.norm(), -1.0, 1.0);
        col[0] = 0.70 - 0.2 * up, col[1] = 0.80 - 0.15 * up, col[2] = 0.95;
      } else {
        Vector3d n = hits[i].normal.cast<double>();
        if (n.dot(rays[i].direction.cast<double>()) > 0) n = -n;
        const double shade = 0.3 + 0.7 * std::max(0.0, n.dot(light));
        const int c = hits[i].primitive < face_comp.size() ? face_comp[hits[i].primitive] : -1;
        comp_px[i] = c >= 0 ? c : -2;
        const double base[3] = {c >= 0 ? 0.85 : 0.5, c >= 0 ? 0.66 : 0.52, c >= 0 ? 0.25 : 0.58};
        for (int a = 0; a < 3; ++a) col[a] = base[a] * shade;
        if (c < 0 && i % 61 == 0) roof_pixels[k].push_back(int(i));  // a sample, for false positives
      }
      for (int a = 0; a < 3; ++a) rgb[i * 3 + std::size_t(a)] = (unsigned char)std::lround(255 * std::clamp(col[a], 0.0, 1.0));
    }
    ImagePose im;
    im.id = 2 * int(k) + 5;  // not contiguous, as COLMAP leaves them
    im.camera_id = cam.id;
    im.name = fmt::format("IMG_{:04d}.jpg", k + 1);
    im.q = Eigen::Quaterniond(v.R).normalized();
    im.t = -(v.R * (origin + v.eye));
    write_image_atomic(dir / "images" / im.name, rgb, W, H, {"jishou synth", "jpeg:92"});
    // Boxes: each component's visible pixels.
    struct Ext {
      int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
      std::size_t n = 0;
    };
    std::vector<Ext> ext(comps.size());
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const int c = comp_px[std::size_t(y) * std::size_t(W) + std::size_t(x)];
        if (c < 0) continue;
        Ext& e = ext[std::size_t(c)];
        e.x0 = std::min(e.x0, x), e.y0 = std::min(e.y0, y), e.x1 = std::max(e.x1, x + 1), e.y1 = std::max(e.y1, y + 1);
        ++e.n;
      }
    for (std::size_t c = 0; c < comps.size(); ++c) {
      const Ext& e = ext[c];
      if (mode[c] == Mode::missed || double(e.n) < st.min_box_pixels) continue;
      CounterRng r(st.seed, mix64(0xB0E5 + k * 1000003 + c));
      if (r.uniform() < st.box_miss_rate) continue;
      const int own = class_index(comps[c].label);
      std::vector<double> s(classes.size());
      for (double& x : s) x = 0.002 + 0.015 * r.uniform();
      if (mode[c] == Mode::wrong) {
        s[std::size_t(confused[c])] = 0.35 + 0.1 * r.uniform();
        s[std::size_t(own)] = s[std::size_t(confused[c])] - 0.05 - 0.1 * r.uniform();
      } else {
        s[std::size_t(own)] = mode[c] == Mode::low ? 0.25 + 0.2 * r.uniform() : 0.6 + 0.35 * r.uniform();
        const std::size_t other = r.below(classes.size());
        if (int(other) != own) s[other] = 0.02 + 0.1 * r.uniform() * (1 - s[std::size_t(own)]);
      }
      ImageBox b;
      b.image = im.name;
      const double bw = e.x1 - e.x0, bh = e.y1 - e.y0;
      b.x0 = std::max(0.0, e.x0 + 0.03 * bw * r.normal());
      b.x1 = std::min(double(W), e.x1 + 0.03 * bw * r.normal());
      b.y0 = std::max(0.0, e.y0 + 0.03 * bh * r.normal());
      b.y1 = std::min(double(H), e.y1 + 0.03 * bh * r.normal());
      if (b.x1 < b.x0 + 2 || b.y1 < b.y0 + 2) continue;
      b.cls = int(std::max_element(s.begin(), s.end()) - s.begin());
      b.confidence = s[std::size_t(b.cls)];
      b.scores = s;
      boxes.boxes.push_back(b);
      rep.box_truth.push_back(int(c));
    }
    set.images.push_back(im);
  }
  // False positives: boxes on bare roof in close views.
  CounterRng fr(st.seed, 0xFA15E);
  std::vector<int> zou;
  for (std::size_t i = 0; i < detector_classes().size(); ++i)
    if (detector_classes()[i].category == Category::zou_shou) zou.push_back(int(i));
  for (int f = 0; f < st.false_positives; ++f) {
    std::vector<std::size_t> close;
    for (std::size_t k = 0; k < views.size(); ++k)
      if (views[k].camera == 0 && !roof_pixels[k].empty()) close.push_back(k);
    if (close.empty()) break;
    const std::size_t k = close[fr.below(close.size())];
    const Camera& cam = set.cameras.at(3);
    const int px = roof_pixels[k][fr.below(roof_pixels[k].size())];
    const double x = px % cam.width, y = px / cam.width, half = 20 + 15 * fr.uniform();
    ImageBox b;
    b.image = set.images[k].name;
    b.x0 = std::max(0.0, x - half), b.x1 = std::min(double(cam.width), x + half);
    b.y0 = std::max(0.0, y - half), b.y1 = std::min(double(cam.height), y + half);
    b.cls = zou[fr.below(zou.size())];
    std::vector<double> s(classes.size());
    for (double& v : s) v = 0.002 + 0.015 * fr.uniform();
    s[std::size_t(b.cls)] = 0.25 + 0.25 * fr.uniform();
    b.confidence = s[std::size_t(b.cls)];
    b.scores = s;
    boxes.boxes.push_back(b);
    rep.box_truth.push_back(-1);
  }
  write_colmap_text(dir / "sparse", set);
  write_image_boxes(dir / "image_boxes.json", boxes);
  rep.photos = set.images.size();
  rep.boxes = boxes.boxes.size();
  return rep;
}

}  // namespace jishou
