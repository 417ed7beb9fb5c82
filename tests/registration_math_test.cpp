// Unit tests of the registration building blocks with exact or derived numbers: Huber penalty,
// Umeyama, the bounded per-axis scale solve, scaling ICP, Eq. 1, FPFH invariance, SAC-IA.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "engine/downsample.hpp"
#include "engine/feature_match.hpp"
#include "engine/features.hpp"
#include "engine/kdtree.hpp"
#include "engine/nearest_index.hpp"
#include "engine/robust_loss.hpp"
#include "engine/sac_ia.hpp"
#include "engine/scale_estimation.hpp"
#include "engine/scaling_icp.hpp"
#include "engine/similarity.hpp"
#include "library/random.hpp"

using namespace jishou;

namespace {
// An asymmetric closed surface sampled densely: an ellipsoid with two off-centre bumps.
std::vector<Eigen::Vector3f> blob(std::size_t n, std::uint64_t seed) {
  CounterRng rng(seed, 0);
  std::vector<Eigen::Vector3f> pts;
  pts.reserve(n);
  const Eigen::Vector3d b1(0.6, 0.3, 0.5), b2(-0.2, -0.7, 0.1);
  while (pts.size() < n) {
    Eigen::Vector3d d(draw_zyx([&] { return rng.normal(); }).data());
    d.normalize();
    double r = 1.0 + 0.35 * std::exp(-(d - b1.normalized()).squaredNorm() * 8) +
               0.25 * std::exp(-(d - b2.normalized()).squaredNorm() * 12);
    pts.push_back((Eigen::Vector3d(0.30 * d.x(), 0.18 * d.y(), 0.12 * d.z()) * r).cast<float>());
  }
  return pts;
}

Similarity known_pose(double sx, double sy, double sz) {
  Similarity T;
  T.R = (Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(0.2, Eigen::Vector3d(1, 1, 0).normalized()))
            .toRotationMatrix();
  T.s = {sx, sy, sz};
  T.t = {0.3, -0.2, 0.5};
  return T;
}
}  // namespace

TEST(Huber, MatchesTheSeedsPiecewiseDefinition) {
  EXPECT_DOUBLE_EQ(huber(0.0, 0.01), 0.0);
  EXPECT_DOUBLE_EQ(huber(0.005, 0.01), 0.5 * 0.005 * 0.005);
  EXPECT_DOUBLE_EQ(huber(-0.005, 0.01), 0.5 * 0.005 * 0.005);
  EXPECT_DOUBLE_EQ(huber(0.03, 0.01), 0.01 * (0.03 - 0.005));
  // Continuous at δ: both branches give δ²/2.
  EXPECT_NEAR(huber(0.01 + 1e-12, 0.01), 0.5e-4, 2e-14);  // slope δ·ε = 1e-14 plus rounding
}

TEST(Umeyama, RecoversAKnownSimilarityExactly) {
  const auto pts = blob(200, 3);
  const Similarity truth = known_pose(1.3, 1.3, 1.3);
  std::vector<Eigen::Vector3d> p, q;
  for (const auto& x : pts) {
    p.push_back(x.cast<double>());
    q.push_back(truth.apply(x.cast<double>()));
  }
  const Similarity est = umeyama(p, q);
  EXPECT_NEAR(est.s.x(), 1.3, 1e-9);
  EXPECT_LT(rotation_angle_deg(est.R, truth.R), 1e-6);
  EXPECT_NEAR((est.t - truth.t).norm(), 0.0, 1e-9);
}

TEST(ScaledPairs, RecoversAnisotropicScaleWithExactPairs) {
  const auto pts = blob(500, 4);
  const Similarity truth = known_pose(1.12, 0.91, 1.05);
  std::vector<Eigen::Vector3d> p, q;
  for (const auto& x : pts) {
    p.push_back(x.cast<double>());
    q.push_back(truth.apply(x.cast<double>()));
  }
  ScalingIcpSettings s;
  s.inner_iterations = 200;
  Similarity init;  // identity start: the alternation must still reach the exact optimum
  const Similarity est = solve_scaled_pairs(p, q, {}, init, s);
  EXPECT_NEAR(est.s.x(), 1.12, 1e-6);
  EXPECT_NEAR(est.s.y(), 0.91, 1e-6);
  EXPECT_NEAR(est.s.z(), 1.05, 1e-6);
  EXPECT_LT(rotation_angle_deg(est.R, truth.R), 1e-4);
}

TEST(ScaledPairs, RespectsTheBounds) {
  const auto pts = blob(500, 5);
  const Similarity truth = known_pose(1.30, 1.0, 0.70);
  std::vector<Eigen::Vector3d> p, q;
  for (const auto& x : pts) {
    p.push_back(x.cast<double>());
    q.push_back(truth.apply(x.cast<double>()));
  }
  ScalingIcpSettings s;
  s.inner_iterations = 100;
  s.scale_lo = Eigen::Vector3d::Constant(0.8);
  s.scale_hi = Eigen::Vector3d::Constant(1.2);
  const Similarity est = solve_scaled_pairs(p, q, {}, truth, s);
  EXPECT_DOUBLE_EQ(est.s.x(), 1.2);
  EXPECT_DOUBLE_EQ(est.s.z(), 0.8);
  EXPECT_GE(est.s.y(), 0.8);
  EXPECT_LE(est.s.y(), 1.2);
}

TEST(ScalingIcp, RecoversAKnownAnisotropicScaleWithinHalfAPercent) {
  // Template: 20k samples; scan: 3k other samples of the same surface, transformed, 1 mm noise.
  const auto templ = blob(20000, 6);
  const auto surf = blob(3000, 7);
  const Similarity truth = known_pose(1.10, 0.92, 1.04);
  CounterRng rng(8, 0);
  std::vector<Eigen::Vector3f> scan;
  for (const auto& x : surf)
    scan.push_back((truth.apply(x.cast<double>()) +
                    0.001 * Eigen::Vector3d(draw_zyx([&] { return rng.normal(); }).data())).cast<float>());
  // Start 4° and 2 cm away with the isotropic mean scale.
  Similarity init = truth;
  init.R = Eigen::AngleAxisd(4 * M_PI / 180, Eigen::Vector3d(0.3, 0.5, 0.8).normalized()).toRotationMatrix() * truth.R;
  init.t += Eigen::Vector3d(0.02, -0.01, 0.01);
  init.s = Eigen::Vector3d::Constant(1.02);
  NearestIndex tree(templ, 0.006f);
  ScalingIcpSettings s;
  s.max_iterations = 80;
  s.max_distance = 0.08;
  s.min_distance = 0.006;
  s.scale_lo = Eigen::Vector3d::Constant(0.8);
  s.scale_hi = Eigen::Vector3d::Constant(1.25);
  const auto res = scaling_icp(tree, scan, init, s);
  // 0.5 % is the bound; the sampling (spacing ≈ 3 mm on a 0.6 m blob) and 1 mm noise
  // leave a per-axis bias far below it.
  EXPECT_NEAR(res.T.s.x() / 1.10, 1.0, 0.005);
  EXPECT_NEAR(res.T.s.y() / 0.92, 1.0, 0.005);
  EXPECT_NEAR(res.T.s.z() / 1.04, 1.0, 0.005);
  EXPECT_LT(rotation_angle_deg(res.T.R, truth.R), 0.5);
  // Point-to-point residual: noise √3·1 mm ≈ 1.7 mm in 3D plus the template sampling gap
  // (20k samples, ≈ 5 mm spacing → ≈ 2.5 mm to the nearest sample): ≈ 3 mm.
  EXPECT_LT(res.rms, 0.004);
  EXPECT_GT(res.inlier_ratio, 0.95);
}

TEST(UprightRotation, IsTheBestTurnAboutZOfTheAxisStoodUp) {
  // M a rotation about z: recovered exactly.
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(1.1, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_LT(rotation_angle_deg(upright_rotation(Rz, Eigen::Vector3d::UnitZ()), Rz), 1e-9);
  // M tilted off upright by 15°: the answer stands z on z and, among those, maximises tr(Rᵀ M)
  // (checked against every heading at 0.01° steps: none beats it).
  const Eigen::Matrix3d M = Eigen::AngleAxisd(0.26, Eigen::Vector3d(1, 0.4, 0).normalized()).toRotationMatrix() * Rz;
  const Eigen::Matrix3d R = upright_rotation(M, Eigen::Vector3d::UnitZ());
  EXPECT_NEAR((R * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);
  const double best = (R.transpose() * M).trace();
  for (int k = 0; k < 36000; ++k) {
    const Eigen::Matrix3d C = Eigen::AngleAxisd(k * M_PI / 18000, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    EXPECT_LE((C.transpose() * M).trace(), best + 1e-12);
  }
  // Another template axis up (−y): it is the one that ends on +z.
  const Eigen::Matrix3d Ry = upright_rotation(M, -Eigen::Vector3d::UnitY());
  EXPECT_NEAR((Ry * -Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(Ry.determinant(), 1.0, 1e-12);
}

TEST(ScalingIcp, UprightTurnsOnlyAboutZAndFindsTheHeading) {
  // The scan: the template turned 0.5 rad about z, shifted and scaled by 1.1; the start upright
  // but 8° off in heading, 3 cm off in place. Upright ICP (point-to-point on the blob,
  // point-to-plane on an ellipsoid with its exact normals) recovers the heading and place, and
  // keeps the up axis exactly up, also with the scan tilted 3° (then it finds the best upright fit).
  const auto blob_templ = blob(20000, 11), blob_surf = blob(3000, 12);
  std::vector<Eigen::Vector3f> ell_templ, ell_normals, ell_surf;
  const Eigen::Vector3d axes(0.30, 0.18, 0.12);
  CounterRng rng(13, 0);
  for (std::size_t i = 0; i < 23000; ++i) {
    const Eigen::Vector3d d = Eigen::Vector3d(draw_zyx([&] { return rng.normal(); }).data()).normalized();
    const Eigen::Vector3d x = axes.cwiseProduct(d);
    (i < 20000 ? ell_templ : ell_surf).push_back(x.cast<float>());
    if (i < 20000) ell_normals.push_back(x.cwiseQuotient(axes.cwiseProduct(axes)).normalized().cast<float>());
  }
  for (const double tilt : {0.0, 3.0})
    for (const bool p2pl : {false, true}) {
      const auto& templ = p2pl ? ell_templ : blob_templ;
      const auto& surf = p2pl ? ell_surf : blob_surf;
      Similarity truth;
      truth.R = Eigen::AngleAxisd(tilt * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      truth.s = Eigen::Vector3d::Constant(1.1);
      truth.t = {0.4, 0.1, -0.3};
      std::vector<Eigen::Vector3f> scan;
      for (const auto& x : surf) scan.push_back(truth.apply(x.cast<double>()).cast<float>());
      Similarity init = truth;
      init.R = Eigen::AngleAxisd(0.5 + 8 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      init.t += Eigen::Vector3d(0.03, -0.02, 0.01);
      NearestIndex tree(templ, 0.006f);
      ScalingIcpSettings s;
      s.max_iterations = 80;
      s.max_distance = 0.08;
      s.min_distance = 0.006;
      s.isotropic = true;
      s.scale_lo = s.scale_hi = Eigen::Vector3d::Constant(1.1);
      s.upright_axis = Eigen::Vector3d::UnitZ();
      s.point_to_plane = p2pl;
      const auto res = scaling_icp(tree, scan, init, s, nullptr, p2pl ? std::span(ell_normals) : std::span<const Eigen::Vector3f>{});
      SCOPED_TRACE(testing::Message() << "tilt " << tilt << "°, point-to-plane " << p2pl);
      EXPECT_NEAR((res.T.R * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-9);
      const double yaw = std::atan2(res.T.R(1, 0), res.T.R(0, 0));
      // Untilted: the heading within 0.2° and the place within 2 mm (3 mm sample spacing).
      // Tilted 3°: the shape's 0.3 m half-length tilted moves its ends ±16 mm in z, which the best
      // upright fit splits: its centre stays within 5 mm and its heading within 0.5°.
      EXPECT_NEAR(yaw, 0.5, (tilt > 0 ? 0.5 : 0.2) * M_PI / 180);
      EXPECT_LT((res.T.t - truth.t).norm(), tilt > 0 ? 0.005 : 0.002);
    }
}

TEST(ScaleEq1, RatioOfAScaledCopyIsTheScale) {
  const auto t = blob(2000, 9);
  std::vector<Eigen::Vector3f> s;
  for (const auto& p : t) s.push_back(1.3f * p + Eigen::Vector3f(5, 6, 7));
  EXPECT_NEAR(scale_eq1(s, t), 1.3, 1e-5);
}

TEST(ScaleEstimate, RobustEstimateResistsClutterThatBreaksEq1) {
  const auto t = blob(4000, 10);
  std::vector<Eigen::Vector3f> s;
  for (const auto& p : t) s.push_back(1.1f * p);
  // A flat "roof" of 6000 points spreading 1.5 m to one side.
  CounterRng rng(11, 0);
  for (int i = 0; i < 6000; ++i) {
    const double y = -0.75 + 1.5 * rng.uniform();  // y before x (draw_zyx)
    s.emplace_back(float(0.2 + 1.5 * rng.uniform()), float(y), -0.15f);
  }
  ScaleSettings ss;
  const ScaleEstimate e = estimate_scale(s, t, ss);
  EXPECT_GT(std::abs(e.eq1 / 1.1 - 1), 0.3);  // Eq. 1 is far off with this clutter
  EXPECT_GE(e.initial, e.lo);
  EXPECT_LE(e.initial, e.hi);
}

TEST(Fpfh, InvariantToRotationAndTranslation) {
  const auto pts = voxel_downsample(blob(20000, 12), 0.02);
  const Similarity T = known_pose(1, 1, 1);
  std::vector<Eigen::Vector3f> moved;
  for (const auto& p : pts) moved.push_back(T.applyf(p));
  KdTree a(pts), b(moved);
  NormalSettings ns;
  const auto na = estimate_normals(pts, a, Eigen::Vector3f::Zero(), ns);
  const auto nb = estimate_normals(moved, b, T.t.cast<float>(), ns);
  std::vector<std::uint32_t> q(pts.size());
  for (std::size_t i = 0; i < q.size(); ++i) q[i] = std::uint32_t(i);
  FpfhSettings fs;
  fs.radius = 0.06;
  const auto fa = compute_fpfh(pts, na, a, q, fs);
  const auto fb = compute_fpfh(moved, nb, b, q, fs);
  double worst = 0;
  for (std::size_t i = 0; i < fa.size(); ++i) {
    double s = 0;
    for (int j = 0; j < 33; ++j) {
      s += fa[i][j];
      worst = std::max(worst, double(std::abs(fa[i][j] - fb[i][j])));
    }
    EXPECT_NEAR(s, 300.0, 1e-2);  // three blocks of 100
  }
  // float32 rounding of the moved coordinates can push a value across a bin edge in a rare pair;
  // one pair of ~60 neighbours moves a bin by about 100/60 ≈ 1.7, two blocks of weighting ≈ 5.
  EXPECT_LT(worst, 5.0);
}

TEST(PairFeatures, KnownGeometry) {
  // Worked by hand. No swap (both normals ⟂ d): u = z, v = d × u = −y, w = u × v = x.
  const Eigen::Vector3f f = pair_features({0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {0, 1, 0});
  EXPECT_NEAR(f.x(), 0.0f, 1e-6);   // θ = atan2(w·n_t, u·n_t) = atan2(0, 0)
  EXPECT_NEAR(f.y(), -1.0f, 1e-6);  // α = v·n_t
  EXPECT_NEAR(f.z(), 0.0f, 1e-6);   // φ = u·d
  // Swap: n2 = (x+z)/√2 is closer to the line, so it becomes the source with d = −x.
  const float h = float(M_SQRT1_2);
  const Eigen::Vector3f g = pair_features({0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {h, 0, h});
  EXPECT_NEAR(g.x(), float(M_PI / 4), 1e-6);
  EXPECT_NEAR(g.y(), 0.0f, 1e-6);
  EXPECT_NEAR(g.z(), -h, 1e-6);
  // Degenerate: the source normal along the line gives zeros, not NaN.
  const Eigen::Vector3f z = pair_features({0, 0, 0}, {1, 0, 0}, {1, 0, 0}, {1, 0, 0});
  EXPECT_TRUE(z.allFinite());
  EXPECT_EQ(z, Eigen::Vector3f::Zero());
}

TEST(SacIa, FindsAKnownPoseOnACleanCloud) {
  const auto dense = blob(20000, 13);
  const double voxel = 0.025;
  const auto key = voxel_downsample(dense, voxel);
  const Similarity truth = known_pose(1.15, 1.15, 1.15);
  std::vector<Eigen::Vector3f> scan_key;
  for (const auto& p : voxel_downsample(blob(20000, 14), voxel)) scan_key.push_back(truth.applyf(p));
  KdTree kt(key), ks(scan_key);
  NormalSettings ns;
  const auto nt = estimate_normals(key, kt, Eigen::Vector3f::Zero(), ns);
  const auto nsn = estimate_normals(scan_key, ks, truth.t.cast<float>(), ns);
  std::vector<std::uint32_t> qt(key.size()), qs(scan_key.size());
  for (std::size_t i = 0; i < qt.size(); ++i) qt[i] = std::uint32_t(i);
  for (std::size_t i = 0; i < qs.size(); ++i) qs[i] = std::uint32_t(i);
  FpfhSettings fs;
  fs.radius = 5 * voxel;
  const auto ft = compute_fpfh(key, nt, kt, qt, fs);
  FpfhSettings fs2 = fs;
  fs2.radius *= 1.15;
  const auto fsn = compute_fpfh(scan_key, nsn, ks, qs, fs2);
  const auto matches = match_features(fsn, ft, 4);
  std::vector<Eigen::Vector3f> score;
  for (auto i : random_subset(dense.size(), 300, 1)) score.push_back(dense[i]);
  KdTree score_tree(scan_key);
  SacIaSettings s;
  s.min_sample_distance = 0.15;
  s.huber_delta = voxel * 1.15;
  s.penalty_cap = 3 * voxel;
  s.inlier_distance = voxel * 1.15;
  const ScoreSet set{score, &score_tree};
  const auto res = sac_ia(key, scan_key, matches, set, s);
  ASSERT_FALSE(res.best.empty());
  const Similarity& est = res.best.front().T;
  // Coarse accuracy is bounded by the keypoint voxel: a few degrees, a voxel or so.
  EXPECT_LT(rotation_angle_deg(est.R, truth.R), 8.0);
  EXPECT_NEAR(est.s.x(), 1.15, 0.08);
  EXPECT_LT((est.t - truth.t).norm(), 2 * voxel);
}
