// The registration chain guarded in the test suite: the 24 public cases of ../shared/bench must
// keep today's success count and false accepts (the figures perf/registration_bench reports), and
// the pose-comparison helper those figures can be read with.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <iostream>
#include <numbers>
#include <fmt/format.h>
#include <string>

#include "engine/bench_case.hpp"
#include "engine/registration.hpp"
#include "tests/fixtures.hpp"
#include "tests/test_support.hpp"

namespace {
using namespace jishou;

TEST(ComparePoses, RecoversAngleScaleAndShiftOfAKnownPose) {
  const Mesh box = test::template_box(0.4, 0.2, 0.3);
  Eigen::Matrix4d truth = Eigen::Matrix4d::Identity();
  truth.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix() *
                                Eigen::Vector3d(1.2, 1.2, 1.2).asDiagonal();
  truth.topRightCorner<3, 1>() = Eigen::Vector3d(500000.0, 4400000.0, 50.0);
  Eigen::Matrix4d est = truth;
  const Eigen::Vector3d s(1.1, 0.95, 1.0);
  est.topLeftCorner<3, 3>() = Eigen::AngleAxisd(std::numbers::pi / 6, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                              truth.topLeftCorner<3, 3>() * s.asDiagonal();
  est.topRightCorner<3, 1>() += Eigen::Vector3d(0.003, -0.004, 0);
  const PoseDifference d = compare_poses(box, est, truth);
  // Tolerances: double round-off over a few products of unit-size matrices (1e-9), and the
  // translation at 4.4e6 m carries ~1e-9 m of round-off.
  EXPECT_NEAR(d.angle_deg, 30.0, 1e-9);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(d.scale_ratio(i), s(i), 1e-12) << i;
  const PoseDifference same = compare_poses(box, truth, truth);
  EXPECT_LT(same.angle_deg, 1e-12);  // a few ulps of R·Rᵀ − I, in degrees
  EXPECT_EQ(same.centroid_shift_m, 0.0);
  // The centroid shift is the mean displacement, so it never exceeds the RMS error (Jensen).
  EXPECT_LE(d.centroid_shift_m, bench_error_m(box, est, truth) + 1e-12);
  EXPECT_GT(d.centroid_shift_m, 0.0);
}

// Today's figures (perf/judge_bench, README): 23 of 24 within the case tolerance and no false
// accept (pub20, fitted upright 350 mm off, was one until the uniqueness test turned it round).
// Success may rise, never fall; issue 15's goal is no false accept here.
constexpr int kPublicSuccessAtLeast = 23;
constexpr int kPublicFalseAcceptsAtMost = 0;

TEST(PublicBench, SuccessCountAndFalseAcceptsHold) {
  JISHOU_REQUIRE_SHARED(shared);
  const auto cases = list_bench_cases(shared / "bench" / "cases");
  ASSERT_EQ(cases.size(), 24u);
  int success = 0, false_accepts = 0;
  std::string table;
  for (const auto& dir : cases) {
    const BenchCase c = load_bench_case(dir);
    ASSERT_TRUE(c.truth) << dir;
    RegistrationSettings rs;  // as `jishou bench` runs a case: seed 1, up prior on any axis, the region
    rs.acceptance.tolerance_m = c.tolerance_m;
    rs.up_any_axis = true;
    rs.region = c.region;
    const RegistrationResult r = register_template(c.templ, c.scan, rs);
    const double e = r.has_pose ? bench_error_m(c.templ, r.T, *c.truth) : INFINITY;
    const bool ok = e < c.tolerance_m;
    success += ok;
    false_accepts += r.status == FitStatus::accepted && !ok;
    if (r.has_pose) {
      const PoseDifference d = compare_poses(c.templ, r.T, *c.truth);
      table += fmt::format("{:<34} {:<10} error {:8.2f} mm  angle {:7.2f}°  shift {:8.2f} mm  scale {:.3f} {:.3f} {:.3f}\n",
                           c.name, to_string(r.status), e * 1000, d.angle_deg, d.centroid_shift_m * 1000,
                           d.scale_ratio.x(), d.scale_ratio.y(), d.scale_ratio.z());
      if (ok) {
        EXPECT_LE(d.centroid_shift_m, e + 1e-12) << c.name;  // mean displacement ≤ RMS
      }
    } else {
      table += fmt::format("{:<34} {:<10} no pose\n", c.name, to_string(r.status));
    }
  }
  EXPECT_GE(success, kPublicSuccessAtLeast) << table;
  EXPECT_LE(false_accepts, kPublicFalseAcceptsAtMost) << table;
  std::cout << table << fmt::format("public bench: {}/24 within tolerance, {} false accepts\n", success, false_accepts);
}

}  // namespace
