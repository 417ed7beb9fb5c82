// Camera poses: projections against hand computation, COLMAP text/binary round trips (spaces in
// names, ids not contiguous), Bundler converted and checked against Bundler's own projection,
// malformed files naming file and line, stored image sizes ignoring EXIF orientation.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <OpenImageIO/imageio.h>
#include <cmath>
#include <cstring>
#include <fmt/format.h>
#include <functional>

#include "detection/cameras.hpp"
#include "library/error.hpp"
#include "test_support.hpp"

namespace jishou {
namespace {
namespace fs = std::filesystem;
using Eigen::Vector2d;
using Eigen::Vector3d;
using test::TempDir;

// A camera at a survey-sized position looking along +x (world), tilted down by `tilt` rad.
ImagePose pose_at(int id, const std::string& name, int camera, const Vector3d& centre, double yaw, double tilt) {
  // Camera axes in world: forward f, right r, down d.
  const Vector3d f(std::cos(tilt) * std::cos(yaw), std::cos(tilt) * std::sin(yaw), -std::sin(tilt));
  const Vector3d r = f.cross(Vector3d::UnitZ()).normalized();
  const Vector3d d = f.cross(r);
  Eigen::Matrix3d R;
  R.row(0) = r.transpose();
  R.row(1) = d.transpose();
  R.row(2) = f.transpose();
  ImagePose im;
  im.id = id;
  im.name = name;
  im.camera_id = camera;
  im.q = Eigen::Quaterniond(R).normalized();
  im.t = -(R * centre);
  return im;
}

CameraSet sample_set() {
  CameraSet s;
  s.cameras[3] = Camera{3, CameraModel::simple_pinhole, 800, 600, {700, 400, 300}};
  s.cameras[17] = Camera{17, CameraModel::opencv, 1024, 768, {900, 905, 512.5, 383.5, -0.12, 0.03, 0.001, -0.0005}};
  s.cameras[1000] = Camera{1000, CameraModel::radial, 640, 480, {500, 320, 240, -0.05, 0.01}};
  s.cameras[4] = Camera{4, CameraModel::simple_radial, 640, 480, {510, 321, 239, 0.02}};
  s.cameras[5] = Camera{5, CameraModel::pinhole, 640, 480, {510, 512, 321, 239}};
  const Vector3d site(500000.0, 4400000.0, 50.0);
  s.images.push_back(pose_at(42, "IMG 0001 north side.jpg", 3, site + Vector3d(-10, 0.5, 8), 0.1, 0.4));
  s.images.push_back(pose_at(7, "IMG_0002.jpg", 17, site + Vector3d(2, -12, 6), 1.5, 0.3));
  s.images.push_back(pose_at(100000, "sub dir/IMG  0003.JPG", 1000, site + Vector3d(1, 2, 30), 0.7, 1.2));
  s.images.push_back(pose_at(8, "four.jpg", 4, site + Vector3d(5, 5, 5), -2.0, 0.2));
  s.images.push_back(pose_at(9, "five.jpg", 5, site + Vector3d(-5, 5, 5), -1.0, 0.2));
  return s;
}

void expect_same(const CameraSet& a, const CameraSet& b) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (const auto& [id, c] : a.cameras) {
    ASSERT_TRUE(b.cameras.count(id)) << id;
    const Camera& d = b.cameras.at(id);
    EXPECT_EQ(c.model, d.model);
    EXPECT_EQ(c.width, d.width);
    EXPECT_EQ(c.height, d.height);
    ASSERT_EQ(c.params.size(), d.params.size());
    for (std::size_t k = 0; k < c.params.size(); ++k) EXPECT_EQ(c.params[k], d.params[k]);
  }
  ASSERT_EQ(a.images.size(), b.images.size());
  for (std::size_t i = 0; i < a.images.size(); ++i) {
    EXPECT_EQ(a.images[i].id, b.images[i].id);
    EXPECT_EQ(a.images[i].name, b.images[i].name);
    EXPECT_EQ(a.images[i].camera_id, b.images[i].camera_id);
    EXPECT_NEAR((a.images[i].q.coeffs() - b.images[i].q.coeffs()).norm(), 0, 1e-15);
    EXPECT_NEAR((a.images[i].t - b.images[i].t).norm(), 0, 1e-9);  // 17 digits of ~4e6 m
  }
}

TEST(Cameras, ProjectionMatchesHandComputation) {
  // Identity pose: x_cam = world. Point (0.1, -0.2, 2): normalised (0.05, -0.1).
  ImagePose im;
  const Vector3d X(0.1, -0.2, 2.0);
  const double u = 0.05, v = -0.1, r2 = u * u + v * v;
  {
    const Camera c{1, CameraModel::pinhole, 800, 600, {1000, 1100, 400, 300}};
    const auto p = project(c, im, X);
    ASSERT_TRUE(p);
    EXPECT_NEAR(p->pixel.x(), 1000 * u + 400, 1e-9);
    EXPECT_NEAR(p->pixel.y(), 1100 * v + 300, 1e-9);
    EXPECT_NEAR(p->depth, 2.0, 1e-12);
  }
  {
    const Camera c{1, CameraModel::simple_radial, 800, 600, {1000, 400, 300, 0.1}};
    const auto p = project(c, im, X);
    EXPECT_NEAR(p->pixel.x(), 1000 * u * (1 + 0.1 * r2) + 400, 1e-9);  // 450.0625
    EXPECT_NEAR(p->pixel.x(), 450.0625, 1e-9);
    EXPECT_NEAR(p->pixel.y(), 1000 * v * (1 + 0.1 * r2) + 300, 1e-9);
  }
  {
    const Camera c{1, CameraModel::radial, 800, 600, {1000, 400, 300, 0.1, -0.2}};
    const auto p = project(c, im, X);
    const double k = 1 + 0.1 * r2 - 0.2 * r2 * r2;
    EXPECT_NEAR(p->pixel.x(), 1000 * u * k + 400, 1e-9);
    EXPECT_NEAR(p->pixel.y(), 1000 * v * k + 300, 1e-9);
  }
  {
    const double k1 = -0.1, k2 = 0.02, p1 = 0.003, p2 = -0.004;
    const Camera c{1, CameraModel::opencv, 800, 600, {1000, 1010, 400, 300, k1, k2, p1, p2}};
    const auto p = project(c, im, X);
    const double rad = k1 * r2 + k2 * r2 * r2;
    const double ud = u + u * rad + 2 * p1 * u * v + p2 * (r2 + 2 * u * u);
    const double vd = v + v * rad + 2 * p2 * u * v + p1 * (r2 + 2 * v * v);
    EXPECT_NEAR(p->pixel.x(), 1000 * ud + 400, 1e-9);
    EXPECT_NEAR(p->pixel.y(), 1010 * vd + 300, 1e-9);
  }
  EXPECT_FALSE(project(Camera{1, CameraModel::pinhole, 8, 6, {10, 10, 4, 3}}, im, Vector3d(0, 0, -1)));
}

TEST(Cameras, SurveyOffsetsKeepPrecision) {
  // A camera 10 m west of a point at survey coordinates, looking east: the point lands at the
  // principal point, and 1 mm north moves it 0.1 px left (f = 1000 px at 10 m).
  const Vector3d C(500000.0, 4400000.0, 50.0), X = C + Vector3d(10, 0, 0);
  const ImagePose im = pose_at(1, "a", 1, C, 0.0, 0.0);
  const Camera cam{1, CameraModel::pinhole, 1000, 1000, {1000, 1000, 500, 500}};
  const auto p = project(cam, im, X);
  EXPECT_NEAR(p->pixel.x(), 500, 1e-6);
  EXPECT_NEAR(p->pixel.y(), 500, 1e-6);
  const auto q = project(cam, im, X + Vector3d(0, 0.001, 0));
  EXPECT_NEAR(q->pixel.x(), 500 - 0.1, 1e-6);  // north is to the left when looking east
  const auto z = project(cam, im, X + Vector3d(0, 0, 0.001));
  EXPECT_NEAR(z->pixel.y(), 500 - 0.1, 1e-6);  // up is image −y
  EXPECT_NEAR((im.centre() - C).norm(), 0, 1e-8);
}

TEST(Cameras, ColmapTextRoundTripWithSpacesAndSparseIds) {
  TempDir t;
  const CameraSet s = sample_set();
  write_colmap_text(t / "sparse", s);
  const CameraSet r = read_colmap_text(t / "sparse");
  expect_same(s, r);
  EXPECT_EQ(r.images[2].name, "sub dir/IMG  0003.JPG");  // inner double space kept
  ASSERT_NE(r.find("IMG 0001 north side.jpg"), nullptr);
  EXPECT_EQ(&r.camera_of(*r.find("IMG_0002.jpg")), &r.cameras.at(17));
  // read_cameras picks the same model from the folder or either file.
  expect_same(s, read_cameras(t / "sparse", t.path()));
  expect_same(s, read_cameras(t / "sparse" / "images.txt", t.path()));
}

TEST(Cameras, ColmapTextAsColmapWritesIt) {
  // Comments, a POINTS2D line with points, an empty one, CRLF line ends, a trailing space.
  TempDir t;
  fs::create_directories(t / "m");
  test::write_bytes(t / "m" / "cameras.txt",
                    "# Camera list with one line of data per camera:\r\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\r\n"
                    "# Number of cameras: 2\r\n1 SIMPLE_PINHOLE 3072 2304 2559.81 1536 1152\r\n"
                    "3 SIMPLE_RADIAL 3072 2304 2559.69 1536 1152 -0.0218531\r\n");
  test::write_bytes(t / "m" / "images.txt",
                    "# Image list with two lines of data per image:\n"
                    "9 0.851773 0.0165051 0.503764 -0.142941 -0.737434 1.02973 3.74354 3 P1180141 copy.JPG \n"
                    "2362.39 248.498 58396 1784.7 268.254 59027 1784.7 268.254 -1\n"
                    "2 0.851773 0.0165051 0.503764 -0.142941 -0.737434 1.02973 3.74354 1 P1180142.JPG\n"
                    "\n");
  const CameraSet s = read_colmap_text(t / "m");
  ASSERT_EQ(s.images.size(), 2u);
  EXPECT_EQ(s.images[0].id, 9);
  EXPECT_EQ(s.images[0].name, "P1180141 copy.JPG");
  EXPECT_EQ(s.images[1].name, "P1180142.JPG");
  EXPECT_EQ(s.cameras.at(3).model, CameraModel::simple_radial);
  EXPECT_DOUBLE_EQ(s.cameras.at(3).params[3], -0.0218531);
  EXPECT_NEAR(s.images[0].t.z(), 3.74354, 1e-12);
}

TEST(Cameras, ColmapBinaryRoundTripAndTextAgree) {
  TempDir t;
  const CameraSet s = sample_set();
  write_colmap_binary(t / "bin", s);
  const CameraSet r = read_colmap_binary(t / "bin");
  expect_same(s, r);
  expect_same(s, read_cameras(t / "bin", t.path()));
  // Byte layout by hand: one PINHOLE camera (id 5), one image with two 2D points.
  std::string cams, ims;
  auto put = [](std::string& b, const auto& v) { b.append(reinterpret_cast<const char*>(&v), sizeof(v)); };
  put(cams, std::uint64_t(1));
  put(cams, std::int32_t(5));
  put(cams, std::int32_t(1));
  put(cams, std::uint64_t(640));
  put(cams, std::uint64_t(480));
  for (double p : {500.0, 501.0, 320.0, 240.0}) put(cams, p);
  put(ims, std::uint64_t(1));
  put(ims, std::int32_t(77));
  for (double v : {1.0, 0.0, 0.0, 0.0, 1.5, -2.5, 3.5}) put(ims, v);
  put(ims, std::int32_t(5));
  ims += std::string("a b.jpg") + '\0';
  put(ims, std::uint64_t(2));
  for (int k = 0; k < 2; ++k) {
    put(ims, 10.0 * k);
    put(ims, 20.0 * k);
    put(ims, std::int64_t(-1));
  }
  fs::create_directories(t / "hand");
  test::write_bytes(t / "hand" / "cameras.bin", cams);
  test::write_bytes(t / "hand" / "images.bin", ims);
  const CameraSet h = read_colmap_binary(t / "hand");
  ASSERT_EQ(h.images.size(), 1u);
  EXPECT_EQ(h.images[0].id, 77);
  EXPECT_EQ(h.images[0].name, "a b.jpg");
  EXPECT_EQ(h.images[0].t, Vector3d(1.5, -2.5, 3.5));
  EXPECT_EQ(h.cameras.at(5).fy(), 501.0);
  // Truncated by one byte: named, with the offset.
  test::write_bytes(t / "hand" / "images.bin", ims.substr(0, ims.size() - 1));
  try {
    read_colmap_binary(t / "hand");
    FAIL() << "a truncated images.bin was accepted";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("images.bin"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
  // An unsupported model id is refused by name.
  std::string fisheye = cams;
  const std::int32_t five = 5;
  std::memcpy(fisheye.data() + 12, &five, 4);  // model id 5 = OPENCV_FISHEYE
  test::write_bytes(t / "hand" / "cameras.bin", fisheye);
  test::write_bytes(t / "hand" / "images.bin", ims);
  try {
    read_colmap_binary(t / "hand");
    FAIL() << "OPENCV_FISHEYE was accepted";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("OPENCV_FISHEYE"), std::string::npos) << e.what();
  }
}

TEST(Cameras, BundlerConvertedAgreesWithBundlersProjection) {
  // Bundler: P = R·X + t, p = −P/P.z, p' = f·(1 + k1|p|² + k2|p|⁴)·p, image origin at the centre,
  // y up. COLMAP pixels: (w/2 + p'.x, h/2 − p'.y).
  const double f = 812.5, k1 = -0.07, k2 = 0.012;
  const int W = 1200, H = 900;
  const Eigen::Matrix3d Rb = Eigen::AngleAxisd(0.3, Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  const Vector3d site(500000.0, 4400000.0, 50.0);
  const Vector3d C = site + Vector3d(3, -20, 4);
  const Vector3d tb = -(Rb * C);
  TempDir t;
  std::string out = "# Bundle file v0.3\n3 0\n";
  out += "0 0 0\n0 0 0\n0 0 0\n0 0 0\n0 0 0\n";  // camera 0: not registered
  auto camera_text = [&](double focal, const Eigen::Matrix3d& R, const Vector3d& tt) {
    std::string s = fmt::format("{:.17g} {:.17g} {:.17g}\n", focal, k1, k2);
    for (int r = 0; r < 3; ++r) s += fmt::format("{:.17g} {:.17g} {:.17g}\n", R(r, 0), R(r, 1), R(r, 2));
    return s + fmt::format("{:.17g} {:.17g} {:.17g}\n", tt.x(), tt.y(), tt.z());
  };
  out += camera_text(f, Rb, tb);
  out += camera_text(f * 1.1, Eigen::Matrix3d::Identity(), Vector3d(0, 0, -5));
  test::write_bytes(t / "bundle.out", out);
  test::write_bytes(t / "list.txt", "skipped.jpg\nview one.jpg 0 812.5\nb.jpg\n");
  const CameraSet s = read_bundler(t / "bundle.out", t / "list.txt", [&](const std::string&) { return std::pair{W, H}; });
  ASSERT_EQ(s.images.size(), 2u);
  const ImagePose& im = *s.find("view one.jpg");
  const Camera& cam = s.camera_of(im);
  EXPECT_EQ(cam.model, CameraModel::radial);
  EXPECT_NEAR((im.centre() - C).norm(), 0, 1e-6);
  int checked = 0;
  for (const Vector3d& P0 : {Vector3d(0.5, -0.3, -5), Vector3d(-1, 0.8, -8), Vector3d(0.2, 0.2, -3), Vector3d(1.5, -1, -10)}) {
    const Vector3d X = Rb.transpose() * (P0 - tb);  // the world point Bundler's camera sees at P0
    const Vector3d P = Rb * X + tb;
    ASSERT_LT(P.z(), 0) << "in front of a Bundler camera means P.z < 0";
    const Vector2d p = -P.head<2>() / P.z();
    const double r = 1 + k1 * p.squaredNorm() + k2 * p.squaredNorm() * p.squaredNorm();
    const Vector2d b = f * r * p;
    const auto q = project(cam, im, X);
    ASSERT_TRUE(q);
    EXPECT_NEAR(q->pixel.x(), W / 2.0 + b.x(), 1e-6);
    EXPECT_NEAR(q->pixel.y(), H / 2.0 - b.y(), 1e-6);
    EXPECT_NEAR(q->depth, -P.z(), 1e-9);
    ++checked;
  }
  EXPECT_EQ(checked, 4);
  // The camera looking down Bundler's −z with R = I: a point straight ahead is at the centre.
  const ImagePose& b = *s.find("b.jpg");
  const auto c = project(s.camera_of(b), b, Vector3d(0, 0, 8));  // P = X + t = (0, 0, 3): behind
  ASSERT_FALSE(c) << "a point behind the Bundler camera (P.z > 0) must not project";
  const auto c2 = project(s.camera_of(b), b, Vector3d(0, 0, 2));  // P = (0, 0, −3): ahead
  ASSERT_TRUE(c2);
  EXPECT_NEAR(c2->pixel.x(), W / 2.0, 1e-9);
  EXPECT_NEAR(c2->pixel.y(), H / 2.0, 1e-9);
  // Image sizes come from the photos when read through read_cameras (list.txt beside the file).
  EXPECT_THROW(read_cameras(t / "bundle.out", t / "no-images"), MissingInput);
}

void expect_data_error(const std::function<void()>& f, const std::vector<std::string>& parts) {
  try {
    f();
    FAIL() << "accepted";
  } catch (const DataError& e) {
    for (const auto& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what() << " lacks " << p;
  }
}

TEST(Cameras, MalformedFilesNameFileAndLine) {
  TempDir t;
  fs::create_directories(t / "m");
  const std::string good_images = "1 1 0 0 0 0 0 0 1 a.jpg\n\n";
  auto with = [&](const std::string& cams, const std::string& ims) {
    test::write_bytes(t / "m" / "cameras.txt", cams);
    test::write_bytes(t / "m" / "images.txt", ims);
    return [&] { read_colmap_text(t / "m"); };
  };
  expect_data_error(with("# c\n\n1 PINHOLE 640 480 500 500 320 x240\n", good_images), {"cameras.txt", "line 3", "x240"});
  expect_data_error(with("1 OPENCV_FISHEYE 640 480 1 2 3 4 5 6 7 8\n", good_images), {"cameras.txt", "line 1", "OPENCV_FISHEYE", "not supported"});
  expect_data_error(with("1 FANCY 640 480 1 2 3\n", good_images), {"line 1", "unknown camera model"});
  expect_data_error(with("1 PINHOLE 640 480 500 500 320\n", good_images), {"line 1", "4 parameters"});
  expect_data_error(with("1 PINHOLE 0 480 500 500 320 240\n", good_images), {"line 1", "width"});
  expect_data_error(with("1 SIMPLE_PINHOLE 640 480 500 320 240\n1 SIMPLE_PINHOLE 640 480 500 320 240\n", good_images),
                    {"line 2", "twice"});
  const std::string cam = "1 SIMPLE_PINHOLE 640 480 500 320 240\n";
  expect_data_error(with(cam, "# x\n1 1 0 0 0 0 0 0 1\n\n"), {"images.txt", "line 2"});
  expect_data_error(with(cam, "1 1 0 0 0 0 0 nan 1 a.jpg\n\n"), {"images.txt", "line 1", "nan"});
  expect_data_error(with(cam, "1 2 0 0 0 0 0 0 1 a.jpg\n\n"), {"images.txt", "line 1", "norm"});
  expect_data_error(with(cam, "1 1 0 0 0 0 0 0 1 a.jpg\n1.5 2.5 3\n2 1 0 0 0 0 0 0 1 b.jpg\n4 5\n"), {"images.txt", "line 4", "triples"});
  expect_data_error(with(cam, "1 1 0 0 0 0 0 0 9 a.jpg\n\n"), {"images.txt", "camera 9"});
  expect_data_error(with(cam, "1 1 0 0 0 0 0 0 1 a.jpg\n\n2 1 0 0 0 0 0 0 1 a.jpg\n\n"), {"images.txt", "twice"});
  // Missing files are MissingInput naming the file.
  fs::remove(t / "m" / "images.txt");
  try {
    read_colmap_text(t / "m");
    FAIL();
  } catch (const MissingInput& e) {
    EXPECT_NE(std::string(e.what()).find("images.txt"), std::string::npos);
  }
  // Bundler: wrong header, wrong count, bad rotation.
  test::write_bytes(t / "list.txt", "a.jpg\n");
  auto size = [](const std::string&) { return std::pair{640, 480}; };
  test::write_bytes(t / "b.out", "# Bundle file v0.2\n1 0\n");
  expect_data_error([&] { read_bundler(t / "b.out", t / "list.txt", size); }, {"b.out", "line 1", "v0.3"});
  test::write_bytes(t / "b.out", "# Bundle file v0.3\n2 0\n");
  expect_data_error([&] { read_bundler(t / "b.out", t / "list.txt", size); }, {"b.out", "2 cameras", "1 images"});
  test::write_bytes(t / "b.out", "# Bundle file v0.3\n1 0\n500 0 0\n1 0 0\n0 2 0\n0 0 1\n0 0 0\n");
  expect_data_error([&] { read_bundler(t / "b.out", t / "list.txt", size); }, {"b.out", "camera 0", "rotation"});
  test::write_bytes(t / "b.out", "# Bundle file v0.3\n1 0\n500 0 0\n1 0 0\n0 1 0\n");
  expect_data_error([&] { read_bundler(t / "b.out", t / "list.txt", size); }, {"b.out", "line"});
}

TEST(Cameras, StoredImageSizeIgnoresExifOrientation) {
  TempDir t;
  const int W = 64, H = 32;
  std::vector<unsigned char> px(std::size_t(W * H * 3), 128);
  auto out = OIIO::ImageOutput::create((t / "rotated.jpg").string());
  ASSERT_TRUE(out);
  OIIO::ImageSpec spec(W, H, 3, OIIO::TypeDesc::UINT8);
  spec.attribute("Orientation", 6);  // "rotate 90° clockwise to view": a viewer shows it 32×64
  ASSERT_TRUE(out->open((t / "rotated.jpg").string(), spec));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()));
  ASSERT_TRUE(out->close());
  {
    auto in = OIIO::ImageInput::open((t / "rotated.jpg").string());
    ASSERT_TRUE(in);
    EXPECT_EQ(in->spec().get_int_attribute("Orientation", 1), 6) << "the test image must carry the EXIF tag";
  }
  EXPECT_EQ(stored_image_size(t / "rotated.jpg"), std::make_pair(W, H));  // as stored, as COLMAP reads it
  EXPECT_THROW(stored_image_size(t / "absent.jpg"), MissingInput);
  test::write_bytes(t / "text.jpg", "not a jpeg");
  EXPECT_THROW(stored_image_size(t / "text.jpg"), DataError);
}

}  // namespace
}  // namespace jishou
