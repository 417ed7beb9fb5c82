// Embree scene, area sampling, virtual scanning and density matching, checked with numbers.
#include "engine/sampling.hpp"

#include <gtest/gtest.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/task_arena.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>

#include "engine/embree_scene.hpp"
#include "library/error.hpp"
#include "library/random.hpp"
#include "tests/fixtures.hpp"

namespace jishou {
namespace {

Mesh cube(float h = 0.5f) { return test::cube_mesh(h); }
Mesh icosphere(int levels, float r = 1.0f) { return test::icosphere_mesh(levels, r); }

// Distance from p to triangle (a, b, c), by projection and, outside, the closest edge point.
double point_triangle_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
  const Eigen::Vector3d q = p - n.dot(p - a) * n;
  const auto inside_edge = [&](const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
    return (v - u).cross(q - u).dot(n) >= 0.0;
  };
  if (inside_edge(a, b) && inside_edge(b, c) && inside_edge(c, a)) return std::abs(n.dot(p - a));
  const auto seg = [&](const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
    const double s = std::clamp((p - u).dot(v - u) / (v - u).squaredNorm(), 0.0, 1.0);
    return (p - (u + s * (v - u))).norm();
  };
  return std::min({seg(a, b), seg(b, c), seg(c, a)});
}

double distance_to_mesh(const Mesh& m, const Eigen::Vector3f& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& f : m.faces)
    best = std::min(best, point_triangle_distance(p.cast<double>(), m.vertices[f[0]].cast<double>(),
                                                  m.vertices[f[1]].cast<double>(), m.vertices[f[2]].cast<double>()));
  return best;
}

// Outward normal of the cube face a surface point lies on (the coordinate at +-h).
Eigen::Vector3f cube_face_normal(const Eigen::Vector3f& p) {
  int axis = 0;
  p.cwiseAbs().maxCoeff(&axis);
  Eigen::Vector3f n = Eigen::Vector3f::Zero();
  n[axis] = p[axis] > 0 ? 1.0f : -1.0f;
  return n;
}

bool bitwise_equal(const Cloud& a, const Cloud& b) {
  return a.origin == b.origin && a.points.size() == b.points.size() && a.normals.size() == b.normals.size() &&
         std::memcmp(a.points.data(), b.points.data(), a.points.size() * sizeof(Eigen::Vector3f)) == 0 &&
         std::memcmp(a.normals.data(), b.normals.data(), a.normals.size() * sizeof(Eigen::Vector3f)) == 0;
}

template <class F>
auto with_threads(int n, F&& f) {
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(n));
  tbb::task_arena arena(n);
  return arena.execute(f);
}

// ---------------------------------------------------------------- Embree scene

TEST(EmbreeScene, SingleRayHitsCubeWithDistanceAndNormal) {
  const Mesh m = cube();
  const EmbreeScene scene(m, "cube");
  EXPECT_EQ(scene.faces(), 12u);
  Ray r;
  r.origin = Eigen::Vector3f(3.0f, 0.1f, -0.2f);
  r.direction = Eigen::Vector3f(-2.0f, 0.0f, 0.0f);  // not unit: t in its units
  const RayHit h = scene.intersect(r);
  ASSERT_TRUE(h.hit);
  EXPECT_NEAR(h.t, 1.25f, 1e-6f);  // 3 - 2t = 0.5
  EXPECT_LT((h.normal - Eigen::Vector3f::UnitX()).norm(), 1e-6f);
  ASSERT_LT(h.primitive, 12u);
  EXPECT_TRUE(h.primitive == 10u || h.primitive == 11u) << h.primitive;  // the +x quad
  r.tfar = 1.0f;  // hit lies beyond tfar
  EXPECT_FALSE(scene.intersect(r).hit);
  r.tfar = std::numeric_limits<float>::infinity();
  r.direction = Eigen::Vector3f(1, 0, 0);  // pointing away
  EXPECT_FALSE(scene.intersect(r).hit);
  r.origin = Eigen::Vector3f(0, 0, 0);  // from inside: hits the +x face from behind
  const RayHit in = scene.intersect(r);
  ASSERT_TRUE(in.hit);
  EXPECT_NEAR(in.t, 0.5f, 1e-6f);
}

TEST(EmbreeScene, PacketEqualsSingleRays) {
  const Mesh m = icosphere(2);
  const EmbreeScene scene(m, "sphere");
  std::vector<Ray> rays(5000);
  for (std::size_t i = 0; i < rays.size(); ++i) {
    CounterRng rng(3, i);
    rays[i].origin = Eigen::Vector3f(0, 0, 3);
    const double dy = rng.uniform() - 0.5;  // y before x (draw_zyx)
    rays[i].direction = Eigen::Vector3f(float(rng.uniform() - 0.5), float(dy), -1.0f);
  }
  std::vector<RayHit> hits(rays.size());
  scene.intersect(rays, hits);
  std::size_t n_hit = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const RayHit s = scene.intersect(rays[i]);
    ASSERT_EQ(s.hit, hits[i].hit);
    if (!s.hit) continue;
    ++n_hit;
    EXPECT_EQ(s.t, hits[i].t);
    EXPECT_EQ(s.primitive, hits[i].primitive);
    // The hit lies on the icosphere: within the chord sagitta of its circumscribed sphere.
    const Eigen::Vector3f p = rays[i].origin + s.t * rays[i].direction;
    EXPECT_LT(distance_to_mesh(m, p), 1e-5);
  }
  EXPECT_GT(n_hit, 1000u);  // the sphere covers a good part of the +-0.5 cone
  std::vector<RayHit> short_hits(3);
  EXPECT_THROW(scene.intersect(rays, short_hits), UsageError);
  Ray bad;
  bad.direction = Eigen::Vector3f::Zero();
  EXPECT_THROW(scene.intersect(bad), UsageError);
  bad.direction = Eigen::Vector3f(std::numeric_limits<float>::quiet_NaN(), 0, 1);
  EXPECT_THROW(scene.intersect(bad), UsageError);
}

TEST(EmbreeScene, BadMeshesAndEmbreeFailuresThrow) {
  const auto expect_data_error = [](const Mesh& m, const std::string& what) {
    try {
      EmbreeScene s(m, "bad.ply");
      FAIL() << "accepted: " << what;
    } catch (const DataError& e) {
      EXPECT_NE(std::string(e.what()).find("bad.ply"), std::string::npos) << e.what();
    }
  };
  expect_data_error(Mesh{}, "empty mesh");
  Mesh m = cube();
  m.faces.clear();
  expect_data_error(m, "no faces");
  m = cube();
  m.faces[3][1] = 8;
  expect_data_error(m, "index out of range");
  m = cube();
  m.vertices[2].x() = std::numeric_limits<float>::quiet_NaN();
  expect_data_error(m, "NaN vertex");
  m = cube();
  m.vertices[2].z() = std::numeric_limits<float>::infinity();
  expect_data_error(m, "Inf vertex");
  m = cube();
  for (auto& v : m.vertices) v = Eigen::Vector3f(1, 2, 3);
  expect_data_error(m, "zero area");
  // Embree refuses the device configuration: an EmbreeError naming the mesh, not a crash.
  try {
    EmbreeScene s(cube(), "cube.ply", "threads=abc");
    FAIL() << "bad Embree config accepted";
  } catch (const EmbreeError& e) {
    EXPECT_NE(std::string(e.what()).find("cube.ply"), std::string::npos) << e.what();
    EXPECT_EQ(e.code(), ExitCode::internal);
  }
}

// Two prototypes, three instances (one of them rotated and scaled per axis): each ray hits the
// instance the geometry puts in front, at the distance and with the normal the transform gives,
// the same one ray at a time, in a coherent stream and in parallel.
TEST(EmbreeInstances, HitsCarryTheInstanceTheFaceAndTheSceneFrameNormal) {
  const Mesh box = test::cube_mesh(0.5f, Eigen::Vector3d(10, 0, 0));  // full coordinates around (10, 0, 0)
  const Mesh ball = icosphere(2, 0.5f);
  const std::vector<const Mesh*> protos = {&box, &ball};
  std::vector<EmbreeInstances::Instance> inst(3);
  inst[0].prototype = 0;  // the box moved back to the origin: [-0.5, 0.5]^3
  inst[0].transform.col(3) = Eigen::Vector3d(-10, 0, 0);
  inst[1].prototype = 1;  // the ball at x = 5
  inst[1].transform.col(3) = Eigen::Vector3d(5, 0, 0);
  // The box turned 90° about z and stretched 2× along its own x (which becomes y), at y = 10.
  const Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  inst[2].prototype = 0;
  inst[2].transform.leftCols<3>() = R * Eigen::Vector3d(2, 1, 1).asDiagonal();
  inst[2].transform.col(3) = R * Eigen::Vector3d(2, 1, 1).asDiagonal() * Eigen::Vector3d(-10, 0, 0) + Eigen::Vector3d(0, 10, 0);
  const EmbreeInstances scene(protos, inst, "two shapes");
  EXPECT_EQ(scene.instances(), 3u);
  const float tol = 1e-5f;  // float vertices of unit size, one transform
  Ray r;
  r.origin = Eigen::Vector3f(3, 0, 0);
  r.direction = Eigen::Vector3f(-1, 0, 0);
  RayHit h = scene.intersect(r);
  ASSERT_TRUE(h.hit);
  EXPECT_EQ(h.instance, 0u);
  EXPECT_NEAR(h.t, 2.5f, tol);
  EXPECT_LT((h.normal - Eigen::Vector3f::UnitX()).norm(), tol);
  r.direction = Eigen::Vector3f(1, 0, 0);  // the ball's near side at x = 4.5 (within its chord sagitta)
  h = scene.intersect(r);
  ASSERT_TRUE(h.hit);
  EXPECT_EQ(h.instance, 1u);
  EXPECT_NEAR(h.t, 1.5f, 0.02f);
  // Along y into the stretched box: its faces at y = 10 ± 1 (2 × 0.5), normal -y in the scene.
  r.origin = Eigen::Vector3f(0.1f, 0, 0.2f);
  r.direction = Eigen::Vector3f(0, 1, 0);
  r.tnear = 1.0f;  // past the first box
  h = scene.intersect(r);
  ASSERT_TRUE(h.hit);
  EXPECT_EQ(h.instance, 2u);
  EXPECT_NEAR(h.t, 9.0f, tol * 10);
  EXPECT_LT((h.normal + Eigen::Vector3f::UnitY()).norm(), tol);
  // A side face of the stretched box: its normal stays unit and along x.
  r.origin = Eigen::Vector3f(-3, 10.5f, 0.1f);
  r.direction = Eigen::Vector3f(1, 0, 0);
  r.tnear = 0;
  h = scene.intersect(r);
  ASSERT_TRUE(h.hit);
  EXPECT_EQ(h.instance, 2u);
  EXPECT_NEAR(h.t, 2.5f, tol * 10);
  EXPECT_LT((h.normal + Eigen::Vector3f::UnitX()).norm(), tol);
  // Many rays: streams and the parallel path equal single rays, hit for hit.
  std::vector<Ray> rays;
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 90; ++x) {
      Ray& q = rays.emplace_back();
      q.origin = Eigen::Vector3f(-2.013f + 0.1f * float(x), -2.007f + 0.25f * float(y), 5);  // off the boxes' edges
      q.direction = Eigen::Vector3f(0, 0, -1);
    }
  std::vector<RayHit> coherent(rays.size()), parallel(rays.size());
  scene.intersect_coherent(rays, coherent);
  scene.intersect(rays, parallel);
  std::size_t hits = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const RayHit one = scene.intersect(rays[i]);
    ASSERT_EQ(one.hit, coherent[i].hit) << i;
    ASSERT_EQ(one.hit, parallel[i].hit) << i;
    if (!one.hit) continue;
    ++hits;
    EXPECT_EQ(one.instance, coherent[i].instance);
    EXPECT_EQ(one.primitive, parallel[i].primitive);
    EXPECT_NEAR(one.t, coherent[i].t, tol);
  }
  EXPECT_GT(hits, 100u);  // about 40 + 30 + 80 rays meet the three shapes' tops
  // Bad instances are refused by name.
  std::vector<EmbreeInstances::Instance> bad(1);
  bad[0].prototype = 2;
  EXPECT_THROW(EmbreeInstances(protos, bad, "x"), UsageError);
  bad[0].prototype = 0;
  bad[0].transform.col(0).setZero();
  EXPECT_THROW(EmbreeInstances(protos, bad, "x"), UsageError);
  Mesh empty;
  const std::vector<const Mesh*> bad_protos = {&empty};
  EXPECT_THROW(EmbreeInstances(bad_protos, {}, "x"), DataError);
}

// ---------------------------------------------------------------- area sampling

TEST(SurfaceSampling, CubeCountSurfaceNormalsAndFaceUniformity) {
  const Mesh m = cube();
  SurfaceSampleSettings s;
  s.points = 120000;
  s.seed = 7;
  const SampleResult r = sample_surface(m, s, "cube");
  ASSERT_EQ(r.cloud.size(), 120000u);
  ASSERT_EQ(r.cloud.normals.size(), 120000u);
  EXPECT_NEAR(r.area, 6.0, 1e-12);
  EXPECT_EQ(r.faces, 12u);
  std::array<int, 6> per_side{};
  for (std::size_t i = 0; i < r.cloud.size(); ++i) {
    const Eigen::Vector3f& p = r.cloud.points[i];
    // On the surface: the largest |coordinate| is 0.5 and the others within [-0.5, 0.5].
    EXPECT_NEAR(p.cwiseAbs().maxCoeff(), 0.5f, 1e-6f) << i;
    const Eigen::Vector3f expected = cube_face_normal(p);
    EXPECT_NEAR(r.cloud.normals[i].norm(), 1.0f, 1e-6f);
    EXPECT_LT((r.cloud.normals[i] - expected).norm(), 1e-6f) << i;
    int axis = 0;
    p.cwiseAbs().maxCoeff(&axis);
    ++per_side[std::size_t(2 * axis + (p[axis] > 0))];
  }
  // Six equal sides: binomial(120000, 1/6) has sd sqrt(N p (1-p)) = 129; allow 5 sd.
  const double sd = std::sqrt(120000.0 * (1.0 / 6.0) * (5.0 / 6.0));
  for (int c : per_side) EXPECT_NEAR(c, 20000.0, 5.0 * sd);
}

TEST(SurfaceSampling, UnequalTrianglesGetCountsProportionalToArea) {
  // 30 disjoint triangles of random size and shape, areas spanning ~100x.
  Mesh m;
  for (std::uint32_t f = 0; f < 30; ++f) {
    CounterRng rng(99, f);
    const Eigen::Vector3f base(float(3 * f), 0, 0);
    const float scale = float(0.1 + rng.uniform());
    for (int k = 0; k < 3; ++k)
      m.vertices.push_back(base + scale * Eigen::Vector3d(draw_zyx([&] { return rng.uniform(); }).data()).cast<float>());
    m.faces.push_back({3 * f, 3 * f + 1, 3 * f + 2});
  }
  m.faces.push_back({0, 0, 1});  // a degenerate face must never be chosen
  const std::size_t n = 200000;
  SurfaceSampleSettings s;
  s.points = n;
  const SampleResult r = sample_surface(m, s);
  std::vector<int> counts(30, 0);
  std::size_t central = 0, in_face0 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = r.cloud.points[i];
    const auto f = std::size_t(std::floor(p.x() / 3.0f + 1e-4f));  // each triangle spans x in [3f, 3f+1.1]
    ASSERT_LT(f, 30u);
    ++counts[f];
    const Eigen::Vector3d a = m.vertices[3 * f].cast<double>(), b = m.vertices[3 * f + 1].cast<double>(),
                          c = m.vertices[3 * f + 2].cast<double>();
    ASSERT_LT(point_triangle_distance(p.cast<double>(), a, b, c), 1e-5) << i;
    const Eigen::Vector3d nf = (b - a).cross(c - a).normalized();
    ASSERT_LT((r.cloud.normals[i].cast<double>() - nf).norm(), 1e-6);
    if (f == 0) {  // within-triangle uniformity: the medial sub-triangle holds 1/4 of the points
      ++in_face0;
      const Eigen::Vector3d q = p.cast<double>();
      const double area = (b - a).cross(c - a).norm();
      const double wa = (b - q).cross(c - q).norm() / area, wb = (c - q).cross(a - q).norm() / area;
      const double wc = 1.0 - wa - wb;
      if (wa < 0.5 && wb < 0.5 && wc < 0.5) ++central;
    }
  }
  double chi2 = 0.0;
  for (std::size_t f = 0; f < 30; ++f) {
    const Eigen::Vector3d a = m.vertices[3 * f].cast<double>();
    const double p = 0.5 * (m.vertices[3 * f + 1].cast<double>() - a).cross(m.vertices[3 * f + 2].cast<double>() - a).norm() / r.area;
    const double expected = double(n) * p;
    // Per face: binomial sd sqrt(N p (1-p)); 5 sd misses with probability < 1e-6 per face.
    EXPECT_NEAR(counts[f], expected, 5.0 * std::sqrt(expected * (1.0 - p))) << "face " << f;
    chi2 += (counts[f] - expected) * (counts[f] - expected) / expected;
  }
  EXPECT_LT(chi2, 58.3);  // chi-square, 29 degrees of freedom: 99.9th percentile
  const double sd4 = std::sqrt(double(in_face0) * 0.25 * 0.75);
  EXPECT_NEAR(double(central), 0.25 * double(in_face0), 5.0 * sd4);
}

TEST(SurfaceSampling, SphereSamplesLieOnSurface) {
  Mesh m = icosphere(3, 2.0f);
  m.origin = Eigen::Vector3d(500000.0, 4400000.0, 50.0);  // carried into the cloud
  SurfaceSampleSettings s;
  s.points = 3000;
  const SampleResult r = sample_surface(m, s);
  EXPECT_EQ(r.cloud.origin, m.origin);
  for (std::size_t i = 0; i < r.cloud.size(); ++i) ASSERT_LT(distance_to_mesh(m, r.cloud.points[i]), 1e-5) << i;
}

TEST(SurfaceSampling, SameSeedSameCloudAtAnyThreadCount) {
  const Mesh m = icosphere(3);
  SurfaceSampleSettings s;
  s.points = 50000;
  s.seed = 1234;
  const Cloud one = with_threads(1, [&] { return sample_surface(m, s).cloud; });
  const Cloud two = with_threads(2, [&] { return sample_surface(m, s).cloud; });
  const Cloud four = with_threads(4, [&] { return sample_surface(m, s).cloud; });
  EXPECT_TRUE(bitwise_equal(one, two));
  EXPECT_TRUE(bitwise_equal(one, four));
  s.seed = 1235;
  EXPECT_FALSE(bitwise_equal(one, sample_surface(m, s).cloud));
}

TEST(SurfaceSampling, SpacingModeGivesRequestedMedianSpacing) {
  // N = ln2 A / (pi S^2) is exact for a planar Poisson process. Departures: the median's sampling
  // error (relative sd 0.72/sqrt(N): 3 % at N = 530 for the coarse cube) and folding at the cube's
  // edges, where a neighbour across the edge is nearer in 3D (about 2 S x 12 m of edges / 6 m^2 =
  // 20 % of the points at S = 5 cm, lowering the median by a few %). +-15 % covers both with margin.
  for (const Mesh& m : {cube(), icosphere(3)}) {
    for (double spacing : {0.02, 0.05}) {
      SurfaceSampleSettings s;
      s.spacing = spacing;
      const SampleResult r = sample_surface(m, s);
      EXPECT_EQ(r.cloud.size(), points_for_spacing(r.area, spacing));
      const double med = median_spacing(r.cloud);
      EXPECT_NEAR(med, spacing, 0.15 * spacing) << "area " << r.area;
      std::printf("spacing %.3f area %.2f points %zu median NN %.5f (%.1f %%)\n", spacing, r.area, r.cloud.size(),
                  med, 100.0 * (med / spacing - 1.0));
      EXPECT_NEAR(r.spacing, spacing, 0.01 * spacing);  // rounding N changes it by < 1 %
    }
  }
}

TEST(SurfaceSampling, BadSettingsThrow) {
  const Mesh m = cube();
  SurfaceSampleSettings s;
  EXPECT_THROW(sample_surface(m, s), UsageError);  // neither
  s.points = 10;
  s.spacing = 0.1;
  EXPECT_THROW(sample_surface(m, s), UsageError);  // both
  s.points = 0;
  s.spacing = -0.1;
  EXPECT_THROW(sample_surface(m, s), UsageError);
  s.spacing = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(sample_surface(m, s), UsageError);
  s.spacing = 1e-9;  // 1e17 points
  EXPECT_THROW(sample_surface(m, s), UsageError);
  s.spacing = 0.1;
  try {
    sample_surface(Mesh{}, s, "empty.obj");
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("empty.obj"), std::string::npos);
  }
}

TEST(ExteriorSamples, FacesInsideClosedPartsAreNotSeenFromOutside) {
  // A unit cube with a cube of half-size 0.2 sunk into its +x face (centre x = 0.45: 0.15 of it
  // stands out) and one of half-size 0.1 wholly inside. Seen from outside: the big cube but the
  // patch the sunk one covers, and the sunk cube's part beyond x = 0.5; nothing of the inner one.
  Mesh m = cube();
  const auto add = [&](float h, const Eigen::Vector3f& at) {
    const Mesh c = cube(h);
    const auto base = std::uint32_t(m.vertices.size());
    for (const auto& v : c.vertices) m.vertices.push_back(v + at);
    for (const auto& f : c.faces) m.faces.push_back({f[0] + base, f[1] + base, f[2] + base});
  };
  add(0.2f, {0.45f, 0, 0});
  add(0.1f, {-0.2f, 0, 0});
  SurfaceSampleSettings ss;
  ss.points = 20000;
  const Cloud sampled = sample_surface(m, ss, "cubes").cloud;
  const auto& pts = sampled.points;
  const std::vector<bool> ext = exterior_samples(m, pts, sampled.normals, 32, "cubes");
  EXPECT_EQ(exterior_samples(m, pts, {}, 32, "cubes"), ext);  // the normal rays first: faster, here the same
  ASSERT_EQ(ext.size(), pts.size());
  constexpr float kEdge = 0.01f;  // samples this near a part's boundary are not judged
  const auto near = [](float a, float b) { return std::abs(a - b) < kEdge; };
  std::size_t judged = 0, wrong = 0, hidden = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3f p = pts[i];
    const bool on_inner = p.cwiseAbs().maxCoeff() < 0.5f - kEdge && (p - Eigen::Vector3f(-0.2f, 0, 0)).cwiseAbs().maxCoeff() < 0.1f + kEdge;
    const Eigen::Vector3f q = (p - Eigen::Vector3f(0.45f, 0, 0)).cwiseAbs();
    const bool on_sunk = !on_inner && q.maxCoeff() < 0.2f + kEdge && p.x() > 0.25f - kEdge && !(near(p.x(), 0.5f) && q.y() < 0.2f);
    if (near(p.x(), 0.5f) || near(std::abs(q.y()), 0.2f) || near(std::abs(q.z()), 0.2f)) continue;
    bool expect;
    if (on_inner) expect = false;
    else if (on_sunk) expect = p.x() > 0.5f;
    else expect = true;  // the big cube's faces, off the covered patch
    ++judged;
    wrong += ext[i] != expect;
    hidden += !ext[i];
  }
  EXPECT_GT(judged, pts.size() / 2);
  EXPECT_GT(hidden, judged / 20);
  EXPECT_EQ(wrong, 0u) << wrong << " of " << judged << " samples judged wrong";
  // An open surface (one face pair) is all exterior.
  Mesh quad;
  quad.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  quad.faces = {{0, 1, 2}, {0, 2, 3}};
  const auto qp = sample_surface(quad, ss, "quad").cloud.points;
  const auto qe = exterior_samples(quad, qp, {}, 32, "quad");
  EXPECT_EQ(std::size_t(std::count(qe.begin(), qe.end(), true)), qp.size());
}

// ---------------------------------------------------------------- virtual scanning

TEST(VirtualScan, CubeFromOneSideSeesOnlyTheNearFace) {
  const Mesh m = cube();
  VirtualScanSettings s;
  s.viewpoints = {Eigen::Vector3d(4.0, 0.0, 0.0)};
  s.rays_per_view = 10000;
  const ScanResult r = virtual_scan(m, s);
  EXPECT_EQ(r.rays, 10000u);
  ASSERT_EQ(r.hits_per_view.size(), 1u);
  EXPECT_EQ(r.hits, r.cloud.size());
  // The +x face subtends a solid angle of ~1/16 sr... i.e. the face is 1 m wide seen from 3.5 m
  // inside a cone of half-angle asin(0.866/4): it covers (2 atan(0.5/3.5) / (2 half))^2 ~ 0.41 of the grid.
  const double half = std::asin(std::sqrt(0.75) / 4.0);
  const double frac = std::pow(2.0 * std::atan(0.5 / 3.5) / (2.0 * half), 2.0);
  EXPECT_NEAR(double(r.hits) / double(r.rays), frac, 0.02);
  for (std::size_t i = 0; i < r.cloud.size(); ++i) {
    EXPECT_NEAR(r.cloud.points[i].x(), 0.5f, 1e-5f) << i;  // never the far side or a side face
    EXPECT_LT((r.cloud.normals[i] - Eigen::Vector3f::UnitX()).norm(), 1e-6f);
  }
}

TEST(VirtualScan, OcclusionAndNormalsFromARing) {
  const Mesh m = cube();
  VirtualScanSettings s;
  s.viewpoints = ring_viewpoints(m, 3, 30.0, 4.0, 10.0);
  s.rays_per_view = 20000;
  const ScanResult r = virtual_scan(m, s);
  ASSERT_EQ(r.hits_per_view.size(), 3u);
  std::size_t start = 0;
  for (std::size_t v = 0; v < 3; ++v) {
    const Eigen::Vector3f vp = s.viewpoints[v].cast<float>();
    EXPECT_GT(r.hits_per_view[v], 2000u);
    for (std::size_t i = start; i < start + r.hits_per_view[v]; ++i) {
      const Eigen::Vector3f& p = r.cloud.points[i];
      EXPECT_NEAR(p.cwiseAbs().maxCoeff(), 0.5f, 1e-5f);
      // Visible faces only: the outward normal of the face hit points towards the scanner.
      EXPECT_GT(cube_face_normal(p).dot(vp - p), 0.0f) << "view " << v << " point " << i;
      EXPECT_GT(r.cloud.normals[i].dot(vp - p), 0.0f);
      EXPECT_NEAR(r.cloud.normals[i].norm(), 1.0f, 1e-6f);
    }
    start += r.hits_per_view[v];
  }
}

TEST(VirtualScan, NoiseHasTheRequestedSigma) {
  const Mesh m = icosphere(3);
  VirtualScanSettings s;
  s.viewpoints = ring_viewpoints(m, 2, 20.0, 3.0);
  s.rays_per_view = 20000;
  const ScanResult clean = virtual_scan(m, s);
  s.noise_sigma = 0.01;
  const ScanResult noisy = virtual_scan(m, s);
  // Noise is drawn after the ray, so the same seed gives the same hits plus noise.
  ASSERT_EQ(clean.cloud.size(), noisy.cloud.size());
  const std::size_t n = clean.cloud.size();
  ASSERT_GT(n, 10000u);
  for (int k = 0; k < 3; ++k) {
    double sum = 0, sum2 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double d = double(noisy.cloud.points[i][k]) - double(clean.cloud.points[i][k]);
      sum += d;
      sum2 += d * d;
    }
    const double mean = sum / double(n), sd = std::sqrt(sum2 / double(n) - mean * mean);
    // Sample sd has relative sd 1/sqrt(2n) (< 0.6 %); 5 % is > 8 of those. Mean: 5 sigma/sqrt(n).
    EXPECT_NEAR(sd, 0.01, 0.05 * 0.01) << "axis " << k;
    EXPECT_NEAR(mean, 0.0, 5.0 * 0.01 / std::sqrt(double(n))) << "axis " << k;
  }
}

TEST(VirtualScan, DeterministicAtAnyThreadCountAndSubsample) {
  Mesh m = icosphere(3);
  m.origin = Eigen::Vector3d(500000.0, 4400000.0, 50.0);
  VirtualScanSettings s;
  s.viewpoints = ring_viewpoints(m, 4, 15.0, 2.5);
  s.rays_per_view = 15000;
  s.noise_sigma = 0.002;
  s.seed = 77;
  const Cloud one = with_threads(1, [&] { return virtual_scan(m, s).cloud; });
  const Cloud two = with_threads(2, [&] { return virtual_scan(m, s).cloud; });
  const Cloud four = with_threads(4, [&] { return virtual_scan(m, s).cloud; });
  EXPECT_EQ(one.origin, m.origin);
  EXPECT_TRUE(bitwise_equal(one, two));
  EXPECT_TRUE(bitwise_equal(one, four));
  s.max_points = 5000;
  const Cloud sub1 = with_threads(1, [&] { return virtual_scan(m, s).cloud; });
  const Cloud sub4 = with_threads(4, [&] { return virtual_scan(m, s).cloud; });
  EXPECT_EQ(sub1.size(), 5000u);
  EXPECT_TRUE(bitwise_equal(sub1, sub4));
  // The subset keeps scan order and is spread over all four views (~1/4 each, binomial sd 31).
  std::size_t j = 0, first_view = 0;
  VirtualScanSettings first = s;  // view 0 alone: its rays draw the same streams as in the full scan
  first.viewpoints = {s.viewpoints[0]};
  first.max_points = 0;
  const std::size_t view0 = virtual_scan(m, first).hits;
  for (const auto& p : sub1.points) {
    while (j < one.size() && one.points[j] != p) ++j;
    ASSERT_LT(j, one.size()) << "subset point not in the full scan, or out of order";
    if (j < view0) ++first_view;
  }
  EXPECT_NEAR(double(first_view), 5000.0 * double(view0) / double(one.size()), 5 * 31.0);
}

TEST(VirtualScan, AngularStepSetsTheGrid) {
  const Mesh m = cube();
  VirtualScanSettings s;
  s.viewpoints = {Eigen::Vector3d(0, 0, 5)};
  s.angular_step_deg = 0.5;
  const ScanResult r = virtual_scan(m, s);
  const double half = std::asin(std::sqrt(0.75) / 5.0);
  const auto g = std::size_t(std::ceil(2.0 * half / (0.5 * std::numbers::pi / 180.0)));
  EXPECT_EQ(r.rays, g * g);
}

TEST(VirtualScan, BadSettingsThrow) {
  const Mesh m = cube();
  VirtualScanSettings s;
  EXPECT_THROW(virtual_scan(m, s), UsageError);  // no viewpoints
  s.viewpoints = {Eigen::Vector3d(0.5, 0.0, 0.0)};  // inside the bounding sphere (r = 0.866)
  EXPECT_THROW(virtual_scan(m, s), UsageError);
  s.viewpoints = {Eigen::Vector3d(5, 0, 0)};
  s.noise_sigma = -1;
  EXPECT_THROW(virtual_scan(m, s), UsageError);
  s.noise_sigma = 0;
  s.jitter = 2;
  EXPECT_THROW(virtual_scan(m, s), UsageError);
  s.jitter = 1;
  s.angular_step_deg = 1e-5;  // ~1e10 rays
  EXPECT_THROW(virtual_scan(m, s), UsageError);
  s.angular_step_deg = 0;
  EXPECT_THROW(virtual_scan(Mesh{}, s, "none.ply"), DataError);
  EXPECT_THROW(ring_viewpoints(m, 0, 0, 3), UsageError);
  EXPECT_THROW(ring_viewpoints(m, 3, 0, 0.5), UsageError);
}

TEST(VirtualScan, RingViewpointsGeometry) {
  Mesh m = cube();
  m.origin = Eigen::Vector3d(10, 20, 30);
  const auto v = ring_viewpoints(m, 4, 30.0, 3.0, 90.0);
  ASSERT_EQ(v.size(), 4u);
  const double d = 3.0 * std::sqrt(0.75);
  for (std::size_t k = 0; k < 4; ++k) {
    const Eigen::Vector3d rel = v[k] - m.origin;
    EXPECT_NEAR(rel.norm(), d, 1e-9);
    EXPECT_NEAR(rel.z(), d * 0.5, 1e-9);  // sin 30
  }
  EXPECT_NEAR(v[0].x() - 10, 0.0, 1e-9);  // azimuth 90: on +y
  EXPECT_GT(v[0].y() - 20, 0.0);
  EXPECT_LT(v[1].x() - 10, 0.0);          // next one at 180: on -x
}

// ---------------------------------------------------------------- density matching

TEST(DensityMatching, Eq1RatioOfAScaledCopyIsTheScale) {
  const Mesh m = icosphere(2);
  SurfaceSampleSettings s;
  s.points = 5000;
  Cloud a = sample_surface(m, s).cloud;
  Cloud b = a;
  for (auto& p : b.points) p = (p * 1.3f + Eigen::Vector3f(3, -2, 7));  // scaled and shifted
  b.origin = Eigen::Vector3d(500000, 4400000, 50);                   // origin does not matter
  EXPECT_NEAR(scale_ratio_eq1(b, a), 1.3, 1e-6);
  EXPECT_NEAR(scale_ratio_eq1(a, b), 1.0 / 1.3, 1e-6);
  // The mean centroid distance of a dense sample of the unit sphere is ~1 (icosphere: < 1).
  EXPECT_NEAR(mean_centroid_distance(a), 1.0, 0.03);
  EXPECT_THROW(mean_centroid_distance(Cloud{}), DataError);
  Cloud point;
  point.points.assign(3, Eigen::Vector3f(1, 1, 1));
  EXPECT_THROW(scale_ratio_eq1(a, point), DataError);
}

TEST(DensityMatching, MedianSpacingOfAGrid) {
  Cloud grid;  // square grid of pitch 0.01: every nearest neighbour is at exactly 0.01
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 100; ++j) grid.points.emplace_back(0.01f * float(i), 0.01f * float(j), 0.0f);
  EXPECT_NEAR(median_spacing(grid), 0.01, 1e-6);
  EXPECT_NEAR(median_spacing(grid, 500, 3), 0.01, 1e-6);  // subset of queries
  Cloud one;
  one.points.emplace_back(0, 0, 0);
  EXPECT_THROW(median_spacing(one), DataError);
}

TEST(DensityMatching, MatchDensityReproducesTheScanSpacing) {
  // "Scan": a virtual scan of a sphere 1.3x the template's size. Template: the unit icosphere.
  const Mesh tmpl = icosphere(3);
  Mesh big = tmpl;
  for (auto& v : big.vertices) v *= 1.3f;
  VirtualScanSettings vs;
  vs.viewpoints = ring_viewpoints(big, 3, 25.0, 3.0);
  vs.rays_per_view = 15000;
  const Cloud scan = virtual_scan(big, vs).cloud;
  const double target = median_spacing(scan);
  const SurfaceSampleSettings ms = match_density(tmpl, scan, 1.3);
  EXPECT_GT(ms.points, 0u);
  Cloud sampled = sample_surface(tmpl, ms).cloud;
  for (auto& p : sampled.points) p *= 1.3f;
  // Same +-15 % argument as the spacing mode: the template count comes from the Poisson formula.
  EXPECT_NEAR(median_spacing(sampled), target, 0.15 * target);
  EXPECT_THROW(match_density(tmpl, scan, 0.0), UsageError);
  EXPECT_THROW(match_density(tmpl, scan, std::numeric_limits<double>::infinity()), UsageError);
}

}  // namespace
}  // namespace jishou
