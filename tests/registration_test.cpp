// End-to-end tests of the registration chain: determinism across thread counts, survey offsets,
// degenerate inputs, and `jishou bench` on generated cases.
#include <gtest/gtest.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/task_arena.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <nlohmann/json.hpp>

#include "engine/bench_case.hpp"
#include "synth/case_generator.hpp"
#include "synth/case_mix.hpp"
#include "engine/registration.hpp"
#include "library/atomic_file.hpp"
#include "library/catalogue.hpp"
#include "synth/starter_library.hpp"
#include "tests/test_support.hpp"

using namespace jishou;

namespace {
using test::starter;
BenchCase make_case(const std::string& code, bool offset, std::uint64_t seed) {
  const Entry* e = starter().find(code);
  EXPECT_NE(e, nullptr) << code;
  CaseSpec spec;
  spec.name = code;
  spec.seed = seed;
  spec.size_m = e->nominal_size_m;
  spec.offset = offset;
  return generate_case(load_mesh(starter(), *e), spec);
}
RegistrationResult fit(const BenchCase& c, int threads) {
  RegistrationSettings rs;
  rs.up_any_axis = true;
  RegistrationResult r;
  tbb::task_arena(threads).execute([&] { r = register_template(c.templ, c.scan, rs); });
  return r;
}
}  // namespace

TEST(Registration, BitIdenticalAtOneTwoAndFourThreads) {
  // Allow 4 workers on a 2-core machine, so the 4-thread arena really runs 4 threads.
  tbb::global_control allow(tbb::global_control::max_allowed_parallelism, 4);
  for (const char* code : {"DHRDEZS02", "SARDECS02"}) {
    const BenchCase c = make_case(code, false, 11);
    const auto r1 = fit(c, 1), r2 = fit(c, 2), r4 = fit(c, 4);
    ASSERT_TRUE(r1.has_pose) << code;
    EXPECT_EQ(r1.T, r2.T) << code;
    EXPECT_EQ(r1.T, r4.T) << code;
    EXPECT_EQ(r1.scale, r4.scale) << code;
    EXPECT_EQ(r1.quality.rms_m, r4.quality.rms_m) << code;
    EXPECT_EQ(r1.status, r4.status) << code;
  }
}

TEST(Registration, SurveyOffsetGivesTheSameFitAsNoOffset) {
  BenchCase with = make_case(starter().entries[5].code, true, 12);
  // The same scan without the offset: only the double origin changes, the float points stay.
  BenchCase without = with;
  const Eigen::Vector3d offset = with.scan.origin;
  without.scan.origin.setZero();
  const auto a = fit(with, 2), b = fit(without, 2);
  ASSERT_TRUE(a.has_pose && b.has_pose);
  Eigen::Matrix4d shifted = b.T;
  shifted.topRightCorner<3, 1>() += offset;
  // 0.1 mm: both runs see identical local floats; only the final double translation differs.
  EXPECT_LT(bench_error_m(with.templ, a.T, shifted), 1e-4);
  EXPECT_LT(bench_error_m(with.templ, a.T, *with.truth), 0.02);
  EXPECT_GT(a.T(0, 3), 4e5);  // the result is in full survey coordinates
}

TEST(Registration, DegenerateInputsGetAStatusNotAPose) {
  const Mesh templ = load_mesh(starter(), starter().entries.front());
  RegistrationSettings rs;
  const auto check = [&](const Cloud& scan, const std::string& why) {
    const auto r = register_template(templ, scan, rs);
    EXPECT_EQ(r.status, FitStatus::degenerate) << why << ": " << r.reason;
    EXPECT_FALSE(r.has_pose) << why;
    EXPECT_FALSE(r.reason.empty());
  };
  Cloud empty;
  check(empty, "empty");
  Cloud few;
  for (int i = 0; i < 5; ++i) few.points.emplace_back(float(i), float(i * i), float(i % 2));
  check(few, "five points");
  Cloud planar, line, same;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) planar.points.emplace_back(i * 0.01f, j * 0.01f, 0.0f);
  for (int i = 0; i < 500; ++i) line.points.emplace_back(i * 0.001f, 2 * i * 0.001f, 0.5f);
  for (int i = 0; i < 500; ++i) same.points.emplace_back(1.0f, 2.0f, 3.0f);
  check(planar, "planar");
  check(line, "collinear");
  check(same, "coincident");
}

TEST(Registration, UpPriorNeverAcceptsAPoseLyingOnItsSide) {
  // The same zou shou scan upright and tipped 50° about x (as a fit lying on a roof slope would
  // be): with the up prior the upright one is found, and no pose tilted past the final limit
  // (20°) is accepted for the tipped one; the observer sees every pose the fine stage kept.
  const BenchCase upright = make_case("DHRDEZS02", false, 21);
  BenchCase tipped = upright;
  Eigen::Vector3f c = Eigen::Vector3f::Zero();
  for (const auto& p : tipped.scan.points) c += p;
  c /= float(tipped.scan.size());
  const Eigen::Matrix3f R = Eigen::AngleAxisf(float(50 * M_PI / 180), Eigen::Vector3f::UnitX()).toRotationMatrix();
  for (auto& p : tipped.scan.points) p = R * (p - c) + c;
  RegistrationSettings rs;
  rs.up_axis = Eigen::Vector3d::UnitZ();
  const auto tilt_deg = [](const Eigen::Matrix4d& T) {
    return std::acos(std::clamp(T.block<3, 1>(0, 2).normalized().z(), -1.0, 1.0)) * 180 / M_PI;
  };
  const auto a = register_template(upright.templ, upright.scan, rs);
  ASSERT_EQ(a.status, FitStatus::accepted) << a.reason;
  EXPECT_LT(bench_error_m(upright.templ, a.T, *upright.truth), 0.02);
  EXPECT_LT(tilt_deg(a.T), 5.0);
  double worst_refined = 0;
  rs.observer = [&](const char* stage, const Eigen::Matrix4d& T, double) {
    if (std::string(stage) == "refined") worst_refined = std::max(worst_refined, tilt_deg(T));
  };
  const auto b = register_template(tipped.templ, tipped.scan, rs);
  EXPECT_LE(worst_refined, rs.max_final_tilt_deg);
  if (b.status == FitStatus::accepted) {
    EXPECT_LE(tilt_deg(b.T), rs.max_final_tilt_deg);
  } else {
    EXPECT_FALSE(b.reason.empty());
  }
  // Without the prior, the tipped scan is fitted where it lies, and accepted only where it is right
  // (this one lands 24 mm off, its scan 4.4 mm from it in the median over 2.2 mm noise: rejected).
  RegistrationSettings free;
  const auto f = register_template(tipped.templ, tipped.scan, free);
  ASSERT_TRUE(f.has_pose) << f.reason;
  EXPECT_GT(tilt_deg(f.T), 40.0);
  Eigen::Matrix4d tip = Eigen::Matrix4d::Identity();
  tip.topLeftCorner<3, 3>() = R.cast<double>();
  tip.topRightCorner<3, 1>() = (c - R * c).cast<double>();
  const bool right = bench_error_m(tipped.templ, f.T, tip * *upright.truth) < 0.02;
  EXPECT_TRUE(f.status != FitStatus::accepted || right) << f.reason;
}

TEST(BenchCli, RunsGeneratedCasesAndWritesJson) {
  test::TempDir dir;
  const auto gen = test::run_cli("bench-gen --out '" + (dir / "cases").string() + "' --count 3 --seed 5");
  ASSERT_EQ(gen.exit_code, 0) << gen.err;
  const auto r = test::run_cli("bench '" + (dir / "cases").string() + "' --threads 2 --json '" + (dir / "b.json").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("success"), std::string::npos);
  const auto j = nlohmann::json::parse(read_file(dir / "b.json"));
  ASSERT_EQ(j["cases"].size(), 3u);
  for (const auto& c : j["cases"]) {
    EXPECT_TRUE(c.contains("name") && c.contains("T") && c.contains("seconds") && c.contains("status"));
    if (!c["T"].is_null()) {
      ASSERT_EQ(c["T"].size(), 4u);
      EXPECT_EQ(c["T"][3][3].get<double>(), 1.0);
    }
  }
  // The first generated case is the clean scenario: it must be fitted within the tolerance.
  EXPECT_TRUE(j["cases"][0]["success"].get<bool>()) << j["cases"][0].dump();
  EXPECT_EQ(j["summary"]["cases"].get<int>(), 3);
  // A missing folder is missing input.
  EXPECT_EQ(test::run_cli("bench /nonexistent/cases").exit_code, 66);
}

TEST(Registration, FacingPriorKeepsEveryPoseWithinItsHeading) {
  // A zou shou scan with its true heading (the truth's +x in plan) as the prior: found, facing
  // within a few degrees of it. With the reversed heading as the prior no refined or final pose
  // turns past the prior's limit: the fit either faces the wrong way within the limit (and is
  // then off the truth) or is rejected — it never reports the true, reversed pose.
  const BenchCase c = make_case("DHRDEZS02", false, 23);
  const Eigen::Vector3d true_x = c.truth->topLeftCorner<3, 3>().col(0);
  const Eigen::Vector3d heading = Eigen::Vector3d(true_x.x(), true_x.y(), 0).normalized();
  const auto plan_off_deg = [](const Eigen::Matrix4d& T, const Eigen::Vector3d& h) {
    const Eigen::Vector3d x = T.topLeftCorner<3, 3>().col(0);
    return std::abs(std::remainder(std::atan2(x.y(), x.x()) - std::atan2(h.y(), h.x()), 2 * M_PI)) * 180 / M_PI;
  };
  RegistrationSettings rs;
  rs.up_axis = Eigen::Vector3d::UnitZ();
  rs.facing = heading;
  const auto a = register_template(c.templ, c.scan, rs);
  ASSERT_EQ(a.status, FitStatus::accepted) << a.reason;
  EXPECT_LT(bench_error_m(c.templ, a.T, *c.truth), 0.02);
  EXPECT_LT(plan_off_deg(a.T, heading), 5.0);
  rs.facing = -heading;
  double worst = 0;
  rs.observer = [&](const char* stage, const Eigen::Matrix4d& T, double) {
    if (std::string(stage) != "coarse") worst = std::max(worst, plan_off_deg(T, -heading));
  };
  const auto b = register_template(c.templ, c.scan, rs);
  EXPECT_LE(worst, rs.max_facing_deg + 1e-6);
  if (b.has_pose && b.status == FitStatus::accepted) {
    EXPECT_GT(bench_error_m(c.templ, b.T, *c.truth), 0.02);
  } else {
    EXPECT_FALSE(b.reason.empty());
  }
}

TEST(Registration, AnUprightFitStandsExactlyUpAtEveryStage) {
  // The generated zou shou case stands upright (its truth tilts the up axis < 1°): fitted upright
  // with its heading, every refined pose and the final one keep +z exactly up, and the fit is
  // the truth within the LoD 300 tolerance.
  const BenchCase c = make_case("DHRDEZS02", false, 23);
  const Eigen::Matrix3d Rt = c.truth->topLeftCorner<3, 3>();
  const auto tilt_deg = [](const Eigen::Matrix3d& L) {
    return std::acos(std::clamp(L.col(2).normalized().z(), -1.0, 1.0)) * 180 / M_PI;
  };
  ASSERT_LT(tilt_deg(Rt), 1.0);
  RegistrationSettings rs;
  rs.up_axis = Eigen::Vector3d::UnitZ();
  rs.upright = true;
  rs.facing = Eigen::Vector3d(Rt(0, 0), Rt(1, 0), 0).normalized();
  double worst = 0;
  int seen = 0;
  rs.observer = [&](const char* stage, const Eigen::Matrix4d& T, double) {
    if (std::string(stage) == "coarse") return;
    worst = std::max(worst, tilt_deg(T.topLeftCorner<3, 3>()));
    ++seen;
  };
  const auto r = register_template(c.templ, c.scan, rs);
  ASSERT_EQ(r.status, FitStatus::accepted) << r.reason;
  EXPECT_GT(seen, 1);
  EXPECT_LT(worst, 1e-6);
  EXPECT_LT(bench_error_m(c.templ, r.T, *c.truth), 0.02);
}

TEST(Registration, AnUprightFitFindsItsLevelFromARegionPaddedAbove) {
  // Features off (no coarse hypotheses): only the yaw seeds at the region's centre start, at the
  // known size (the building's grade). The region is the truth's box padded above by PAD of its
  // height, so the seeds start PAD/2 of it too high: from there alone the fit is not accepted;
  // the retry a step below finds the level, within the LoD 300 tolerance. (A step is 0.15 of the
  // size; with PAD 0.6 or more the start is beyond a step's reach and neither try is accepted.)
  constexpr double kPad = 0.4;
  const BenchCase c = make_case("DHRDEZS02", false, 23);
  const Eigen::Matrix4d& Tt = *c.truth;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& v : c.templ.vertices) {
    const Eigen::Vector3d w = Tt.topLeftCorner<3, 3>() * v.cast<double>() + Tt.topRightCorner<3, 1>();
    lo = lo.cwiseMin(w), hi = hi.cwiseMax(w);
  }
  hi.z() += kPad * (hi.z() - lo.z());
  RegistrationSettings rs;
  rs.up_axis = Eigen::Vector3d::UnitZ();
  rs.upright = true;
  rs.facing = Eigen::Vector3d(Tt(0, 0), Tt(1, 0), 0).normalized();
  rs.region = std::pair{lo, hi};
  rs.scale_prior = Tt.topLeftCorner<3, 3>().col(0).norm();
  rs.scale.lo = 0.98, rs.scale.hi = 1.02;
  rs.coarse.min_hypotheses = rs.coarse.max_hypotheses = 0;
  const auto r = register_template(c.templ, c.scan, rs);
  ASSERT_EQ(r.status, FitStatus::accepted) << r.reason;
  EXPECT_LT(bench_error_m(c.templ, r.T, Tt), 0.02);
  rs.upright_z_step_of_size = 0;  // the retry starts where the first try did
  const auto no_step = register_template(c.templ, c.scan, rs);
  EXPECT_NE(no_step.status, FitStatus::accepted) << bench_error_m(c.templ, no_step.T, Tt);
}

namespace {
RegistrationResult fit_shape(double asymmetry, std::uint64_t seed) {
  CounterRng rng(seed, 1);
  CaseSpec spec;
  spec.name = "shape";
  spec.seed = seed;
  spec.size_m = 0.4;
  const BenchCase c = generate_case(near_symmetric_shape(asymmetry, rng), spec);
  RegistrationSettings rs;
  rs.up_any_axis = true;
  return register_template(c.templ, c.scan, rs);
}
}  // namespace

// A shape its own half turn maps onto (two equal end knobs) fits its scan as well either way
// round: the fit must say ambiguous (the rival turned ~180°, scoring as well), never accepted.
// The same body with one knob 60 % larger has one answer and is accepted with no close rival.
TEST(Registration, AShapeItsOwnHalfTurnIsAmbiguousNotAccepted) {
  for (std::uint64_t seed : {3u, 4u}) {
    const RegistrationResult sym = fit_shape(0.0, seed);
    ASSERT_TRUE(sym.has_pose);
    EXPECT_EQ(sym.status, FitStatus::ambiguous) << sym.reason;
    EXPECT_GT(sym.quality.runner_up, AcceptanceSettings{}.max_runner_up);
    EXPECT_GT(sym.quality.runner_up_turn_deg, 150.0);
    EXPECT_GT(sym.quality.runner_up_apart_m, AcceptanceSettings{}.tolerance_m);
    const RegistrationResult odd = fit_shape(0.6, seed);
    EXPECT_EQ(odd.status, FitStatus::accepted) << odd.reason;
    EXPECT_LE(odd.quality.runner_up, AcceptanceSettings{}.max_runner_up);
  }
}

TEST(Acceptance, ANearTieWithADistinctPoseIsAmbiguous) {
  FitQuality q;
  q.rms_m = 0.004;
  q.coverage = 0.8;
  q.inliers = 2000;
  q.scan_noise_m = 0.003;
  q.residual_m = 0.003;
  const AcceptanceSettings s;
  q.runner_up = s.max_runner_up - 0.01;
  EXPECT_EQ(accept_fit(q, s).status, FitStatus::accepted);
  q.runner_up = s.max_runner_up + 0.01;
  const Verdict v = accept_fit(q, s);
  EXPECT_EQ(v.status, FitStatus::ambiguous);
  EXPECT_NE(v.reason.find("nearly as well"), std::string::npos) << v.reason;
}

// The mix gives each scenario in turn; its strongly anisotropic case spreads the true per-axis
// scale by at least 14 % (singular values of the truth's linear part), as the judge set needs.
TEST(CaseMix, EveryScenarioInTurnAndTheStrongSpreadHolds) {
  const std::vector<CaseSource> sources = library_sources(starter());
  CaseMix mix(sources, 7);
  const auto& tags = scenario_tags();
  for (std::size_t i = 0; i < tags.size(); ++i) {
    const MixedCase m = mix.next();
    EXPECT_EQ(m.scenario, tags[i]);
    if (m.scenario != "aniso-strong" && m.scenario != "one-sided" && m.scenario != "near-symmetric") continue;
    const BenchCase c = generate_case(m.mesh, m.spec);
    const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(c.truth->topLeftCorner<3, 3>()).singularValues();
    if (m.scenario == "aniso-strong") {
      EXPECT_GE(sv.maxCoeff() / sv.minCoeff(), 1.14 - 1e-9);
    } else {
      EXPECT_NEAR(sv.maxCoeff() / sv.minCoeff(), 1.0, 1e-9) << m.scenario;
    }
    EXPECT_GT(c.scan.size(), 1000u) << m.scenario;
  }
}
