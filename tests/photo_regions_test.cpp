// Photos to cloud on hand-made scenes: occlusion (a point behind a wall inside a box is not
// taken), background and stray clusters dropped, merging across photos and fused class scores.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <oneapi/tbb/global_control.h>

#include "detection/photo_regions.hpp"
#include "detection/confidence_rule.hpp"
#include "library/error.hpp"

namespace jishou {
namespace {
using Eigen::Vector3d;

const Vector3d kSite(500000.0, 4400000.0, 50.0);

// Points on the surface of an axis-aligned box (full coordinates), about `step` apart.
void add_box_surface(Cloud& c, const Vector3d& lo, const Vector3d& hi, double step) {
  const Vector3d e = hi - lo;
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      const int na = std::max(1, int(e(a) / step)), nb = std::max(1, int(e(b) / step));
      for (int i = 0; i <= na; ++i)
        for (int j = 0; j <= nb; ++j) {
          Vector3d p = lo;
          p(axis) = side ? hi(axis) : lo(axis);
          p(a) = lo(a) + e(a) * i / na;
          p(b) = lo(b) + e(b) * j / nb;
          c.points.push_back((p - c.origin).cast<float>());
        }
    }
}

// A camera at `eye` looking at `target` (COLMAP pose), id/name from `k`.
ImagePose look(int k, const Vector3d& eye, const Vector3d& target) {
  const Vector3d f = (target - eye).normalized();
  const Vector3d r = f.cross(Vector3d::UnitZ()).normalized();
  const Vector3d d = f.cross(r);
  Eigen::Matrix3d R;
  R.row(0) = r.transpose();
  R.row(1) = d.transpose();
  R.row(2) = f.transpose();
  ImagePose im;
  im.id = 10 + k;
  im.name = "photo " + std::to_string(k) + ".jpg";
  im.camera_id = 1;
  im.q = Eigen::Quaterniond(R);
  im.t = -(R * eye);
  return im;
}

// The image box around the projection of a world box (its 8 corners).
ImageBox box_around(const CameraSet& s, std::size_t image, const Vector3d& lo, const Vector3d& hi, int cls, double conf) {
  const ImagePose& im = s.images[image];
  const Camera& cam = s.camera_of(im);
  ImageBox b;
  b.image = im.name;
  b.x0 = b.y0 = 1e9, b.x1 = b.y1 = -1e9;
  for (int i = 0; i < 8; ++i) {
    const Vector3d c((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z());
    const auto p = project(cam, im, c);
    b.x0 = std::min(b.x0, p->pixel.x()), b.x1 = std::max(b.x1, p->pixel.x());
    b.y0 = std::min(b.y0, p->pixel.y()), b.y1 = std::max(b.y1, p->pixel.y());
  }
  b.cls = cls;
  b.confidence = conf;
  return b;
}

CameraSet one_camera() {
  CameraSet s;
  s.cameras[1] = Camera{1, CameraModel::pinhole, 800, 600, {700, 700, 400, 300}};
  return s;
}

bool contains(const BoxRegion& r, const Vector3d& p) {
  return (p.array() >= r.lo.array() - 1e-6).all() && (p.array() <= r.hi.array() + 1e-6).all();
}

TEST(PhotoRegions, PointBehindAWallInsideTheBoxIsNotTaken) {
  // Camera 6 m south of a 2 m wall (at y = 0); a 0.4 m object 1 m behind the wall, hidden.
  Cloud cloud;
  cloud.origin = kSite;
  add_box_surface(cloud, kSite + Vector3d(-1, -0.05, 0), kSite + Vector3d(1, 0.05, 2), 0.02);
  const Vector3d olo = kSite + Vector3d(-0.2, 0.8, 0.8), ohi = kSite + Vector3d(0.2, 1.2, 1.2);
  add_box_surface(cloud, olo, ohi, 0.02);
  CameraSet s = one_camera();
  s.images.push_back(look(0, kSite + Vector3d(0, -6, 1), kSite + Vector3d(0, 0, 1)));
  ImageBoxes boxes;
  boxes.classes = {"long"};
  boxes.boxes.push_back(box_around(s, 0, olo, ohi, 0, 0.9));  // a detector "sees" the hidden object
  const PhotoRegions pr = photo_regions(cloud, s, boxes);
  const BoxRegion& r = pr.regions[0];
  ASSERT_GT(r.frustum_points, 200u);
  // The wall in front is what the box shows: the region lies on the wall, not behind it.
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_LE(r.hi.y() - kSite.y(), 0.05 + 1e-4) << "points behind the wall were taken";
  EXPECT_FALSE(contains(r, 0.5 * (olo + ohi)));
  EXPECT_LT(r.visible_points, r.frustum_points / 2 + 1);
}

TEST(PhotoRegions, ObjectKeptBackgroundAndStrayClusterDropped) {
  // A 0.4 m object 5 m in front of the camera, a large wall 3 m behind it filling the box's
  // corners, and a small separate blob beside the object inside the box.
  Cloud cloud;
  cloud.origin = kSite;
  const Vector3d olo = kSite + Vector3d(-0.2, -0.2, 0.8), ohi = kSite + Vector3d(0.2, 0.2, 1.2);
  add_box_surface(cloud, olo, ohi, 0.015);
  add_box_surface(cloud, kSite + Vector3d(-3, 3, -1), kSite + Vector3d(3, 3.1, 3), 0.03);
  const Vector3d blo = kSite + Vector3d(0.32, -0.25, 0.75), bhi = kSite + Vector3d(0.4, -0.15, 0.85);
  add_box_surface(cloud, blo, bhi, 0.015);
  CameraSet s = one_camera();
  s.images.push_back(look(0, kSite + Vector3d(0.3, -5, 2.5), kSite + Vector3d(0, 0, 1)));
  ImageBoxes boxes;
  boxes.classes = {"long"};
  ImageBox b = box_around(s, 0, olo, ohi, 0, 0.8);
  const double w = b.x1 - b.x0;
  b.x0 -= 0.15 * w, b.x1 += 0.3 * w, b.y0 -= 0.15 * w, b.y1 += 0.15 * w;  // loose box: background, blob inside
  boxes.boxes.push_back(b);
  const PhotoRegions pr = photo_regions(cloud, s, boxes);
  const BoxRegion& r = pr.regions[0];
  ASSERT_TRUE(r.ok) << r.reason;
  // The region is the object's visible side: inside the object's box grown by the spacing, and
  // covering most of its extent across the view (x) and in height (z).
  const double tol = 0.03;
  EXPECT_TRUE((r.lo.array() >= olo.array() - tol).all() && (r.hi.array() <= ohi.array() + tol).all())
      << "region " << (r.lo - kSite).transpose() << " .. " << (r.hi - kSite).transpose();
  EXPECT_GT(r.hi.x() - r.lo.x(), 0.35);
  EXPECT_GT(r.hi.z() - r.lo.z(), 0.35);
  ASSERT_EQ(pr.detections.size(), 1u);
  // One photo, seen from one side: the detection's region reaches behind to the object's centre.
  const PhotoDetection& d = pr.detections[0];
  const Vector3d c = 0.5 * (olo + ohi);
  EXPECT_TRUE((c.array() >= d.lo.array()).all() && (c.array() <= d.hi.array()).all());
  EXPECT_LT(d.hi.y() - kSite.y(), 2.0) << "the extension must not reach the wall";
}

TEST(PhotoRegions, MergedAcrossPhotosWithFusedScores) {
  // Two objects 1.5 m apart; photos from the south, the north-east and the north-west. Object A is
  // boxed in all three, object B in two. Scores over classes {long, feng, shi}.
  Cloud cloud;
  cloud.origin = kSite;
  const Vector3d alo = kSite + Vector3d(-0.2, -0.2, 0), ahi = kSite + Vector3d(0.2, 0.2, 0.4);
  const Vector3d blo = kSite + Vector3d(1.3, -0.2, 0), bhi = kSite + Vector3d(1.7, 0.2, 0.4);
  add_box_surface(cloud, alo, ahi, 0.015);
  add_box_surface(cloud, blo, bhi, 0.015);
  CameraSet s = one_camera();
  const Vector3d mid = kSite + Vector3d(0.75, 0, 0.2);
  s.images.push_back(look(0, mid + Vector3d(0, -6, 3), mid));
  s.images.push_back(look(1, mid + Vector3d(4, 4, 3), mid));
  s.images.push_back(look(2, mid + Vector3d(-4, 4, 3), mid));
  ImageBoxes boxes;
  boxes.classes = {"long", "feng", "shi"};
  auto add = [&](std::size_t im, const Vector3d& lo, const Vector3d& hi, std::vector<double> scores) {
    ImageBox b = box_around(s, im, lo, hi, 0, 0);
    b.cls = int(std::max_element(scores.begin(), scores.end()) - scores.begin());
    b.confidence = scores[std::size_t(b.cls)];
    b.scores = scores;
    boxes.boxes.push_back(b);
  };
  add(0, alo, ahi, {0.7, 0.2, 0.1});
  add(0, blo, bhi, {0.04, 0.1, 0.8});
  add(1, alo, ahi, {0.5, 0.4, 0.1});
  add(2, alo, ahi, {0.3, 0.6, 0.1});
  add(2, blo, bhi, {0.0, 0.2, 0.6});
  const PhotoRegions pr = photo_regions(cloud, s, boxes);
  for (const auto& r : pr.regions) ASSERT_TRUE(r.ok) << "box " << r.box << ": " << r.reason;
  ASSERT_EQ(pr.detections.size(), 2u);
  const PhotoDetection& a = pr.detections[0];
  const PhotoDetection& b = pr.detections[1];
  EXPECT_EQ(a.boxes, (std::vector<std::size_t>{0, 2, 3}));
  EXPECT_EQ(b.boxes, (std::vector<std::size_t>{1, 4}));
  EXPECT_EQ(a.photos, 3u);
  // Fused = mean over the photos: long (0.7+0.5+0.3)/3 = 0.5, feng (0.2+0.4+0.6)/3 = 0.4, shi 0.1.
  ASSERT_EQ(a.ranked.size(), 3u);
  EXPECT_EQ(a.ranked[0].first, 0);
  EXPECT_NEAR(a.ranked[0].second, 0.5, 1e-12);
  EXPECT_EQ(a.ranked[1].first, 1);
  EXPECT_NEAR(a.ranked[1].second, 0.4, 1e-12);
  EXPECT_NEAR(a.ranked[2].second, 0.1, 1e-12);
  // B: shi (0.8+0.6)/2, feng 0.15; long (0.04+0)/2 = 0.02 is below min_alternative: left out.
  ASSERT_EQ(b.ranked.size(), 2u);
  EXPECT_EQ(b.ranked[0].first, 2);
  EXPECT_NEAR(b.ranked[0].second, 0.7, 1e-12);
  EXPECT_EQ(b.ranked[1].first, 1);
  EXPECT_NEAR(b.ranked[1].second, 0.15, 1e-12);
  // Seen from several sides, each merged region holds its object's centre and not the other's.
  auto in = [](const PhotoDetection& d, const Vector3d& p) {
    return (p.array() >= d.lo.array()).all() && (p.array() <= d.hi.array()).all();
  };
  EXPECT_TRUE(in(a, 0.5 * (alo + ahi)));
  EXPECT_FALSE(in(a, 0.5 * (blo + bhi)));
  EXPECT_TRUE(in(b, 0.5 * (blo + bhi)));
  EXPECT_FALSE(in(b, 0.5 * (alo + ahi)));
}

TEST(PhotoRegions, DeterministicAtAnyThreadCountAndUnknownImagesRefused) {
  Cloud cloud;
  cloud.origin = kSite;
  add_box_surface(cloud, kSite + Vector3d(-0.2, -0.2, 0), kSite + Vector3d(0.2, 0.2, 0.4), 0.02);
  CameraSet s = one_camera();
  ImageBoxes boxes;
  boxes.classes = {"long"};
  for (int k = 0; k < 6; ++k) {
    const double a = k * 1.0;
    s.images.push_back(look(k, kSite + Vector3d(5 * std::cos(a), 5 * std::sin(a), 2), kSite + Vector3d(0, 0, 0.2)));
    boxes.boxes.push_back(box_around(s, std::size_t(k), kSite + Vector3d(-0.2, -0.2, 0), kSite + Vector3d(0.2, 0.2, 0.4), 0, 0.9));
  }
  PhotoRegions one, many;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = photo_regions(cloud, s, boxes);
  }
  many = photo_regions(cloud, s, boxes);
  ASSERT_EQ(one.detections.size(), 1u);
  ASSERT_EQ(many.detections.size(), 1u);
  EXPECT_EQ(one.detections[0].lo, many.detections[0].lo);
  EXPECT_EQ(one.detections[0].hi, many.detections[0].hi);
  EXPECT_EQ(one.detections[0].photos, 6u);
  boxes.boxes[3].image = "not there.jpg";
  try {
    photo_regions(cloud, s, boxes);
    FAIL() << "a box on an unknown image was accepted";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("not there.jpg"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("box 3"), std::string::npos) << e.what();
  }
}

TEST(FusedConfidenceRule, VariantsOfOneTypeAreOneType) {
  // A fused "chuishou" at 0.77 stands for two template variants; a noise alternative scores better.
  const std::vector<Candidate> c = {{"DGRDECS01", 0.77, "chuishou"}, {"DGRDECS02", 0.77, "chuishou"},
                                    {"DGRDEZS01", 0.12, "xianren"}, {"DGRDEZS02", 0.1, "long"}};
  std::vector<std::string> calls;
  auto fit = [&](const std::string& code) {
    calls.push_back(code);
    const double score = code == "DGRDECS01" ? 1e-4 : code == "DGRDECS02" ? 8e-5 : 5e-5;
    return TypeFit{{FitStatus::accepted, "ok"}, score};
  };
  RuleOutcome r = apply_confidence_rule(c, {}, fit);  // threshold 0.5: high → that type, both variants
  EXPECT_EQ(r.tried, (std::vector<std::string>{"DGRDECS01", "DGRDECS02"}));
  EXPECT_EQ(r.code, "DGRDECS02");
  EXPECT_EQ(r.fit_index, 1u);
  EXPECT_EQ(r.status, FitStatus::accepted);
  calls.clear();
  ConfidenceRuleSettings low;
  low.threshold = 0.9;  // low → the top three types, all their codes; the lowest passing score
  r = apply_confidence_rule(c, low, fit);
  EXPECT_EQ(r.tried, (std::vector<std::string>{"DGRDECS01", "DGRDECS02", "DGRDEZS01", "DGRDEZS02"}));
  EXPECT_EQ(r.code, "DGRDEZS01");
  low.top_n = 2;
  r = apply_confidence_rule(c, low, fit);
  EXPECT_EQ(r.tried, (std::vector<std::string>{"DGRDECS01", "DGRDECS02", "DGRDEZS01"}));
  // Codes without a type are each their own: a tie at the top registers only the first by code.
  r = apply_confidence_rule({{"B", 0.6, ""}, {"A", 0.6, ""}}, {}, fit);
  EXPECT_EQ(r.tried, (std::vector<std::string>{"A"}));
}

}  // namespace
}  // namespace jishou
