// The roof room: the parametric model, the fit on generated roofs of every form (noise and an
// occluded patch), the ridge walk and the slot rules (a missing beast, an extra low bump, a
// grade-1 row of two), no roof in a ground plane or a pole, and the end-to-end cloud path.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <iterator>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <tbb/task_arena.h>

#include "library/random.hpp"
#include "roof/component_finder.hpp"
#include "roof/outward_heading.hpp"
#include "roof/ridge_run_in.hpp"
#include "roof/robust_line.hpp"
#include "roof/roof_finder.hpp"
#include "roof/roof_fit.hpp"
#include "roof/top_surface.hpp"
#include <fmt/format.h>

#include "tests/test_support.hpp"

namespace {
using namespace jishou;
namespace fs = std::filesystem;
using Eigen::Vector3d;

constexpr double kNoise = 0.003;    // survey noise of the generated roofs (m)
constexpr double kSpacing = 0.05;   // their point spacing (m)

RoofModel truth_model(RoofForm form, bool dbl) {
  RoofModel m;
  m.form = form;
  m.double_eave = dbl;
  m.roof_type = roof_type_of(form, dbl);
  m.origin = Vector3d(500123.4, 4400567.8, 50.0);
  m.axis = 0.3;  // halls are not aligned with the survey grid
  m.half_length = form == RoofForm::pyramid ? 5.0 : 8.0;
  m.half_depth = 5.0;
  m.eave_z = dbl ? 9.0 : 6.0;
  m.rise = 3.2;
  m.concavity = 0.3;  // 举架: steeper at the ridge
  m.end_run = 5.0;
  m.gable_run = 2.2;
  if (dbl) {
    m.lower_half_length = m.half_length + 1.5;
    m.lower_half_depth = m.half_depth + 1.5;
    m.lower_eave_z = 5.0;
    m.lower_slope = 0.45;
  }
  return m;
}

// The roof top sampled on a jittered grid with noise, a patch left out (occlusion), and walls
// below the eaves down to the ground.
Cloud roof_cloud(const RoofModel& m, std::uint64_t seed) {
  Cloud c;
  c.origin = m.origin;
  CounterRng rng(seed, 7);
  const double X = std::max(m.half_length, m.lower_half_length), Y = std::max(m.half_depth, m.lower_half_depth);
  for (double u = -X; u <= X; u += kSpacing)
    for (double v = -Y; v <= Y; v += kSpacing) {
      const double uu = u + kSpacing * (rng.uniform() - 0.5), vv = v + kSpacing * (rng.uniform() - 0.5);
      if (uu > 0.2 * X && uu < 0.45 * X && vv > 0.1 * Y && vv < 0.4 * Y) continue;  // occluded
      const double h = m.height(uu, vv);
      if (!std::isfinite(h)) continue;
      const Vector3d w = m.to_survey(Vector3d(uu, vv, h + kNoise * rng.normal()));
      c.points.push_back((w - c.origin).cast<float>());
    }
  for (double z = 0; z < m.eave_z - 0.5; z += 0.1)  // a wall under the (upper) eave, seen from the ground
    for (double u = -m.half_length + 1.0; u <= m.half_length - 1.0; u += 0.1)
      c.points.push_back((m.to_survey(Vector3d(u, -m.half_depth + 1.0, z)) - c.origin).cast<float>());
  return c;
}

// Ridge solids 0.35 m over every crest, or over the main ridge only (defined with the ridge-row
// cases below).
void add_ridge_solids(Cloud& c, const RoofModel& m, double offset, bool side_faces, bool main_only = false);

// Derived tolerances: the eave edges come from the outermost points (one spacing), heights from
// thousands of points with kNoise noise (the 举架 profile fixes them to well under a centimetre).
void expect_recovered(const RoofModel& t, const RoofFit& f) {
  ASSERT_EQ(f.status, RoofFitStatus::found) << f.reason;
  const RoofModel& m = f.model;
  EXPECT_EQ(m.form, t.form) << f.reason;
  EXPECT_EQ(m.double_eave, t.double_eave) << f.reason;
  EXPECT_NEAR(std::remainder(m.axis - t.axis, 3.14159265358979 / 2), 0.0, 2 * kSpacing / t.half_length);
  EXPECT_NEAR(m.half_length, t.half_length, 2 * kSpacing);
  EXPECT_NEAR(m.half_depth, t.half_depth, 2 * kSpacing);
  const Vector3d o = m.to_survey(Vector3d(0, 0, m.eave_z)), ot = t.to_survey(Vector3d(0, 0, t.eave_z));
  EXPECT_LT((o - ot).norm(), 2 * kSpacing);
  EXPECT_NEAR(m.rise, t.rise, 0.02);
  EXPECT_NEAR(m.concavity, t.concavity, 0.03);
  if (t.form == RoofForm::gable_hip) {
    EXPECT_NEAR(m.gable_run, t.gable_run, 4 * kSpacing);
  }
  if (t.form == RoofForm::hip) {
    EXPECT_NEAR(m.end_run, t.end_run, 4 * kSpacing);
  }
  EXPECT_LT(f.rms_m, 2 * kNoise);
}

TEST(RoofFit, RecoversEveryFormWithNoiseAndOcclusion) {
  for (RoofForm form : {RoofForm::gable, RoofForm::hip, RoofForm::gable_hip, RoofForm::pyramid})
    for (bool dbl : {false, true}) {
      if (dbl && form == RoofForm::gable) continue;
      SCOPED_TRACE(roof_type_of(form, dbl));
      const RoofModel t = truth_model(form, dbl);
      expect_recovered(t, fit_roof(roof_cloud(t, 3)));
    }
}

// Something standing out of one eave along a part of it (a crown's rim, an awning) tilts that
// side's edge line; the slopes fix the axis: a gable roof's height changes by its pitch for every
// centimetre across, so the fitted axis is within a few hundredths of a degree of the truth
// (at 0.01° the roof's ends move 1.4 mm across, under the noise), and its eaves stay where they are.
TEST(RoofFit, SlopesFixTheAxisWhenAnEaveEdgeIsPulled) {
  const RoofModel t = truth_model(RoofForm::gable, false);
  Cloud c = roof_cloud(t, 6);
  for (double u = 1.0; u <= 6.0; u += 0.05)
    for (double w = 0.05; w <= 0.6 * (u - 1.0) / 5.0 + 0.05; w += 0.05)  // a wedge growing out of the −v eave
      c.points.push_back((t.to_survey(Vector3d(u, -t.half_depth - w, t.eave_z - 0.05)) - c.origin).cast<float>());
  const RoofFit f = fit_roof(c);
  ASSERT_EQ(f.status, RoofFitStatus::found) << f.reason;
  EXPECT_NEAR(std::remainder(f.model.axis - t.axis, 3.14159265358979 / 2), 0.0, 0.0005);  // 0.03°
  EXPECT_NEAR(f.model.half_depth, t.half_depth, 2 * kSpacing);
  EXPECT_LT(f.rms_m, 2 * kNoise);
}

// SO or SF by where the gable walls stand: walls 0.4 m inside the roof's ends with bargeboards
// hanging 0.4 m at the verge (which are no wall) make SO; walls flush with the ends make SF.
// The walls also tell SO from SF where the fitted frame sits 0.18 m along the ridge from the walls'
// middle (clutter at one end pulls a footprint's end edge): the overhang is the roof's half
// length less half the walls' distance apart, whichever end's wall is scanned the denser.
TEST(RoofFit, GableWallsInsideTheEndsAreSOFlushAreSFBargeboardsAside) {
  const RoofModel t = truth_model(RoofForm::gable, false);
  for (double shift : {0.0, 0.18})
    for (double inset : {0.4, 0.0}) {
      SCOPED_TRACE(fmt::format("inset {} shift {}", inset, shift));
      Cloud c = roof_cloud(t, 7);
      add_ridge_solids(c, t, 0.0, false, true);  // a main ridge on the crest: no round ridge (SG)
      for (int sx : {-1, 1}) {
        const double step = sx < 0 ? 0.03 : 0.05;  // the −u wall (the inner one when shifted) scanned the denser
        for (double v = -0.55 * t.half_depth; v <= 0.55 * t.half_depth; v += step) {
          const double top = t.height(sx * (t.half_length - 1e-6), v);
          for (double z = 0; z < top - 0.1; z += step)  // the gable wall, up under the roof
            c.points.push_back((t.to_survey(Vector3d(sx * (t.half_length - inset) + shift, v, z)) - c.origin).cast<float>());
          if (inset > 0)
            for (double z = top - 0.4; z < top - 0.05; z += 0.03)  // the bargeboard at the verge
              c.points.push_back((t.to_survey(Vector3d(sx * (t.half_length - 0.02), v, z)) - c.origin).cast<float>());
        }
      }
      const RoofFit f = fit_roof(c);
      ASSERT_EQ(f.status, RoofFitStatus::found) << f.reason;
      EXPECT_EQ(f.model.roof_type, inset > 0 ? "SO" : "SF") << f.reason;
    }
}

// A flush gable whose −u wall is hidden and whose −u end holds a dense column 0.8 m inside it (a
// narrow plane, as a column or a trunk is) is SF by its +u wall alone: the column is no wall.
TEST(RoofFit, AColumnAtAGableEndIsNoWall) {
  const RoofModel t = truth_model(RoofForm::gable, false);
  Cloud c = roof_cloud(t, 7);
  add_ridge_solids(c, t, 0.0, false, true);
  for (double v = -0.55 * t.half_depth; v <= 0.55 * t.half_depth; v += 0.05) {
    const double top = t.height(t.half_length - 1e-6, v);
    for (double z = 0; z < top - 0.1; z += 0.05)
      c.points.push_back((t.to_survey(Vector3d(t.half_length, v, z)) - c.origin).cast<float>());
  }
  for (double v = -0.1; v <= 0.1; v += 0.01)
    for (double z = 0; z < t.eave_z + 1.5; z += 0.01)
      c.points.push_back((t.to_survey(Vector3d(-(t.half_length - 0.8), v, z)) - c.origin).cast<float>());
  const RoofFit f = fit_roof(c);
  ASSERT_EQ(f.status, RoofFitStatus::found) << f.reason;
  EXPECT_EQ(f.model.roof_type, "SF") << f.reason;
  EXPECT_NE(f.reason.find("one end's wall seen"), std::string::npos) << f.reason;
}

// A gable roof whose slopes roll over the crest (its points up to 0.35 m either side of the crest
// line lie 5–15 cm under the sharp crest) and stand no main ridge is SG; the same roof with its
// ridge solids is not. The slopes' fit is the same: only the roof type changes.
TEST(RoofFit, ARoundRidgeIsSGAMainRidgeOverTheCrestIsNot) {
  const RoofModel t = truth_model(RoofForm::gable, false);
  Cloud round = roof_cloud(t, 9);
  const double apex = t.height(0, 0);
  for (auto& p : round.points) {
    const Vector3d f = t.to_frame(round.origin + p.cast<double>());
    if (std::abs(f.y()) < 0.35)
      p = (t.to_survey(Vector3d(f.x(), f.y(), std::min(f.z(), apex - 0.05 - 0.3 * (0.35 - std::abs(f.y()))))) - round.origin).cast<float>();
  }
  const RoofFit f = fit_roof(round);
  ASSERT_EQ(f.status, RoofFitStatus::found) << f.reason;
  EXPECT_EQ(f.model.roof_type, "SG") << f.reason;
  EXPECT_NE(f.reason.find("no main ridge over the crest"), std::string::npos) << f.reason;
  for (const RidgeLine& r : ridge_lines(f.model)) EXPECT_NE(r.kind, RidgeKind::main);
  Cloud sharp = roof_cloud(t, 9);
  add_ridge_solids(sharp, t, 0.0, false);
  const RoofFit g = fit_roof(sharp);
  ASSERT_EQ(g.status, RoofFitStatus::found) << g.reason;
  EXPECT_NE(g.model.roof_type, "SG") << g.reason;
  EXPECT_NE(g.reason.find("a main ridge 0.3"), std::string::npos) << g.reason;  // 0.35 m over the crest, less the median's share of slope
}

TEST(RoofFit, GivenTypeIsUsedAndAContradictionSaid) {
  const RoofModel t = truth_model(RoofForm::hip, false);
  RoofFitSettings st;
  st.roof_type = "SA";
  const RoofFit f = fit_roof(roof_cloud(t, 4), st);
  ASSERT_EQ(f.status, RoofFitStatus::found);
  EXPECT_EQ(f.model.roof_type, "SA");
  EXPECT_NE(f.warning.find("fits SH better"), std::string::npos) << f.warning;
}

TEST(RoofFit, NoRoofInAGroundPlaneOrAPole) {
  Cloud ground;
  ground.origin = Vector3d(500000, 4400000, 50);
  for (double x = -10; x < 10; x += 0.1)
    for (double y = -10; y < 10; y += 0.1) ground.points.emplace_back(float(x), float(y), 0.0f);
  RoofFit f = fit_roof(ground);
  EXPECT_EQ(f.status, RoofFitStatus::no_roof);
  EXPECT_NE(f.reason.find("no roof found"), std::string::npos);
  EXPECT_NE(f.reason.find("ground plane"), std::string::npos) << f.reason;
  for (double z = 0; z < 8; z += 0.02) ground.points.emplace_back(0.0f, 0.0f, float(z));  // a pole
  f = fit_roof(ground);
  EXPECT_EQ(f.status, RoofFitStatus::no_roof);
  EXPECT_NE(f.reason.find("a wall, a pole or a statue"), std::string::npos) << f.reason;
}

// A hip roof with ridge solids and bumps on one hip: a row (outer end first) of `row` bumps
// at the slots listed, a taller chui shou behind them, and optionally a low extra bump.
struct RowCase {
  std::vector<int> slots;
  bool extra_low_bump = false;
  double solid_offset = 0;  // the solids (and what stands on them) this far beside the fitted ridge line (m)
  bool side_faces = false;  // the solids' vertical sides scanned densely (a ground station's view)
  int stray_over = -1;      // a single stray return 0.4 m over this slot's beast (a mixed pixel)
  double beast_len = 0.16;  // the beasts' length along the ridge (m; slots 0.42 m apart)
  bool chui_like_beast = false;  // the innermost bump the size of a beast (the chui shou unseen)
  bool seats = false;  // every bump level-based on a seat block standing on the solid at its high end
};

// Ridge solids 0.35 m over every crest of m, 0.3 m wide, `offset` m beside the ridge line; their
// vertical sides scanned too with `side_faces`; only the main ridge's with `main_only`.
void add_ridge_solids(Cloud& c, const RoofModel& m, double offset, bool side_faces, bool main_only) {
  for (const RidgeLine& r : ridge_lines(m, 0.05)) {
    if (main_only && r.kind != RidgeKind::main) continue;
    for (double s = 0; s < r.length(); s += 0.03) {
      Vector3d d;
      const Vector3d p = r.at(s, &d);
      const Vector3d side = Vector3d(-d.y(), d.x(), 0).normalized();
      for (double l = -0.15; l <= 0.15; l += 0.03)
        c.points.push_back((m.to_survey(p + (offset + l) * side + Vector3d(0, 0, 0.35)) - c.origin).cast<float>());
      if (side_faces)
        for (double z = 0; z < 0.35; z += 0.01)
          for (double l : {-0.15, 0.15})
            c.points.push_back((m.to_survey(p + (offset + l) * side + Vector3d(0, 0, z)) - c.origin).cast<float>());
    }
  }
}

Cloud hip_with_row(const RoofModel& m, const RowCase& rc) {
  Cloud c = roof_cloud(m, 5);
  add_ridge_solids(c, m, rc.solid_offset, rc.side_faces);
  const auto ridges = ridge_lines(m, 0.05);
  const RidgeLine* hip = nullptr;
  for (const auto& r : ridges)
    if (r.kind == RidgeKind::hip && !hip) hip = &r;
  auto bump = [&](double s, double len, double height) {
    const double base = hip->at(s + len / 2).z() + 0.35;  // a seat's top: the solid's at the bump's high end
    for (double a = -len / 2; a <= len / 2; a += 0.015) {
      Vector3d d;
      const Vector3d p = hip->at(s + a, &d);
      const Vector3d side = Vector3d(-d.y(), d.x(), 0).normalized();
      const Vector3d at = p + rc.solid_offset * side;
      const double foot = rc.seats ? base - p.z() : 0.35;  // over the junction
      for (double z = 0; z <= height; z += 0.015)
        c.points.push_back((m.to_survey(at + Vector3d(0, 0, foot + z)) - c.origin).cast<float>());
      for (double z = 0.35; rc.seats && z < foot; z += 0.015)  // the seat's sides
        for (double l : {-0.08, 0.08}) c.points.push_back((m.to_survey(at + l * side + Vector3d(0, 0, z)) - c.origin).cast<float>());
    }
  };
  const double pitch = 0.42;
  for (int k : rc.slots) bump(0.55 + pitch * k, rc.beast_len, 0.3);
  if (rc.stray_over >= 0) {
    Vector3d d;
    const Vector3d p = hip->at(0.55 + pitch * rc.stray_over, &d);
    const Vector3d side = Vector3d(-d.y(), d.x(), 0).normalized();
    c.points.push_back((m.to_survey(p + rc.solid_offset * side + Vector3d(0, 0, 0.35 + 0.3 + 0.4)) - c.origin).cast<float>());
  }
  const int last = rc.slots.empty() ? 0 : rc.slots.back();
  if (rc.chui_like_beast) bump(0.55 + pitch * (last + 1), rc.beast_len, 0.3);
  else bump(0.55 + pitch * (last + 1) + 0.15, 0.3, 0.55);  // the chui shou
  if (rc.extra_low_bump) bump(0.55 + pitch * (last + 1) + 0.8, 0.1, 0.12);  // behind it, low
  return c;
}

const RidgeRow& row_of(const ComponentSearch& s, RidgeKind kind, int bumps_at_least) {
  for (const auto& r : s.rows)
    if (r.kind == kind && r.bumps >= bumps_at_least) return r;
  static RidgeRow none;
  return none;
}

// Tree crowns are left out of the roof region: a blob of rough tops (up and down from cell to
// cell, as a crown's leaf clusters are) is marked, a ridge solid (a rough line as narrow as a
// ridge) and the smooth slope are not.
TEST(TopSurface, CrownsAreVegetationRidgesAndSlopesAreNot) {
  jishou::Cloud c;
  jishou::CounterRng rng(5, 1);
  // The grid starts at the cloud's lowest x and y, (−6, −5) (the ground line and the roof's
  // edge): the samples lie between its cell boundaries.
  for (double x = -5.975; x < 6; x += 0.05)
    for (double y = -4.975; y < 5; y += 0.05) {
      double z = 5 + 0.3 * std::abs(x - 2);                           // two slopes meeting at x = 2 …
      if (std::abs(x - 2) < 0.15) z += 0.4;                           // … under a ridge solid 0.3 m wide
      const bool crown = std::hypot(x + 3.5, y) < 1.6;                // a crown over the slope, its
      const int ci = int(std::floor((x + 6) / 0.25)), cj = int(std::floor((y + 5) / 0.25));
      if (crown) z = 6.8 + (((ci + cj) & 1) ? 0.5 : -0.5) + 0.05 * rng.uniform();  // leaf clusters, up and down
      c.points.emplace_back(float(x), float(y), float(z));
    }
  for (double x = -6; x <= 6; x += 0.1) c.points.emplace_back(float(x), 7.0f, 0.0f);  // some ground
  c.points.emplace_back(-6.0f, -5.0f, 0.0f);
  const jishou::TopSurface t = jishou::top_surface(c, 0.25, 0.3);
  const std::vector<std::uint8_t> veg = jishou::vegetation_cells(t);
  int crown = 0, crown_marked = 0, other_marked = 0, ridge_marked = 0;
  for (int j = 0; j < t.ny; ++j)
    for (int i = 0; i < t.nx; ++i) {
      const double x = t.x0 + (i + 0.5) * t.cell, y = t.y0 + (j + 0.5) * t.cell;
      const bool in_crown = std::hypot(x + 3.5, y) < 1.2;
      // The crown's rim (mixed slope and leaves) may be taken up to the window's half width (0.875 m)
      // and a cell past the crown's edge at 1.6 m.
      const bool clear = std::hypot(x + 3.5, y) > 3.0;
      const bool marked = veg[std::size_t(j * t.nx + i)] != 0;
      if (in_crown) ++crown, crown_marked += marked;
      if (clear && marked) ++other_marked;
      if (std::abs(x - 2) < 0.4) ridge_marked += marked;
    }
  EXPECT_GT(crown, 50);
  EXPECT_GE(crown_marked, int(0.8 * crown));
  EXPECT_EQ(other_marked, 0);
  EXPECT_EQ(ridge_marked, 0);
}

// The ridge solid need not stand on the fitted slopes' junction (a gable ridge sits on the verge,
// a fit misses an edge by a decimetre or two) and its sides may be scanned more densely than its
// top: the crest is still the solid's top, so the row is three beasts and a chui shou, each as
// small as it is (0.16 m along the ridge, the chui shou 0.3 m, on a solid 0.3 m wide).
TEST(ComponentFinder, CrestIsTheSolidsTopBesideTheLineAndOverDenseSides) {
  const RoofModel m = truth_model(RoofForm::hip, false);
  for (double offset : {0.0, 0.2, -0.25}) {
    SCOPED_TRACE(offset);
    RowCase rc{{0, 1, 2}, false, offset, true};
    const ComponentSearch s = find_components(hip_with_row(m, rc), m);
    const RidgeRow& r = row_of(s, RidgeKind::hip, 3);
    ASSERT_GE(r.ridge, 0);
    EXPECT_EQ(r.grade, 2);
    EXPECT_NEAR(r.crest_height_m, 0.35, 0.02);
    std::vector<std::string> labels;
    for (const auto& c : s.components)
      if (c.ridge == r.ridge) {
        labels.push_back(c.label);
        // Its survey box (axis-aligned, so grown by the hall's heading): under a metre across,
        // where the solid taken for a component would make it the hip's length.
        EXPECT_LT((c.hi - c.lo).head<2>().norm(), 1.0) << c.label;
        EXPECT_LT(c.height_m, 0.6) << c.label;
      }
    EXPECT_EQ(labels, (std::vector<std::string>{"chuishou", "xianren", "long", "feng"}));
  }
}

// A crown a laser sees into (points all through its volume, its top a smooth dome: no roughness
// to go by) is vegetation; so is none of a wall under the eave (points all the way down, but one
// cell thin) and the band under an eave (its underside and the floor: two layers, 1.5 m wide).
TEST(TopSurface, ACrownSeenIntoIsVegetationAWallAndAnEaveBandAreNot) {
  jishou::Cloud c;
  jishou::CounterRng rng(9, 2);
  for (double x = -5.975; x < 6; x += 0.05)  // a roof slab at 6 m, its eave along x = 6
    for (double y = -4.975; y < 5; y += 0.05) c.points.emplace_back(float(x), float(y), 6.0f);
  for (double x = 4.5; x < 6; x += 0.05)      // under the eave: its underside and a floor at 1 m
    for (double y = -4.975; y < 5; y += 0.05) {
      c.points.emplace_back(float(x), float(y), 5.7f);
      c.points.emplace_back(float(x), float(y), 1.0f);
    }
  for (double z = 0; z < 5.7; z += 0.05)       // the wall under the slab, one cell thin
    for (double y = -4.975; y < 5; y += 0.05) c.points.emplace_back(4.5f, float(y), float(z));
  for (int i = 0; i < 60000; ++i) {            // the crown: 3 m radius, 4 to 10 m, beside the roof
    const Vector3d p = Vector3d(draw_zyx([&] { return rng.uniform() * 2 - 1; }).data());
    if (p.norm() <= 1) c.points.emplace_back(float(-3 + 3 * p.x()), float(8 + 3 * p.y()), float(7 + 3 * p.z()));
  }
  for (double x = -6; x <= 6; x += 0.1) c.points.emplace_back(float(x), 12.0f, 0.0f);  // ground
  const jishou::TopSurface t = jishou::top_surface(c, 0.25, 0.3);
  const std::vector<std::uint8_t> veg = jishou::vegetation_cells(t);
  int crown = 0, crown_marked = 0, roof_marked = 0;
  for (int j = 0; j < t.ny; ++j)
    for (int i = 0; i < t.nx; ++i) {
      // Cell centres in the cloud's coordinates (the grid is local to the cloud's centre).
      const double x = t.origin.x() + t.x0 + (i + 0.5) * t.cell, y = t.origin.y() + t.y0 + (j + 0.5) * t.cell;
      const bool marked = veg[std::size_t(j * t.nx + i)] != 0;
      const double r = std::hypot(x + 3, y - 8);
      if (r < 2.0) ++crown, crown_marked += marked;
      // The slab away from the crown (its rim may take the cells within the window beyond 3 m).
      if (r > 4.0 && std::abs(x) < 6 && std::abs(y) < 5) roof_marked += marked;
    }
  EXPECT_GT(crown, 150);
  EXPECT_GE(crown_marked, int(0.8 * crown));
  EXPECT_EQ(roof_marked, 0);

}

// A bump's height is its top but for a few points: one stray return 0.4 m over the dragon of a
// grade-1 row must not make the immortal beside it look like a low extra bump (half its height).
TEST(ComponentFinder, AStrayReturnDoesNotMakeABeastTallerThanItsRow) {
  const RoofModel m = truth_model(RoofForm::hip, false);
  RowCase rc{{0, 1}, false, 0.0, false, 1};
  const ComponentSearch s = find_components(hip_with_row(m, rc), m);
  const RidgeRow& r = row_of(s, RidgeKind::hip, 3);
  ASSERT_GE(r.ridge, 0);
  EXPECT_EQ(r.grade, 1);
  std::vector<std::string> labels;
  for (const auto& c : s.components)
    if (c.ridge == r.ridge) {
      labels.push_back(c.label);
      if (c.label == "long") {
        EXPECT_LT(c.height_m, 0.35);  // 0.3 m tall; the stray would say 0.7
      }
    }
  EXPECT_EQ(labels, (std::vector<std::string>{"chuishou", "xianren", "long"}));
}

// A tile end seen only from above (its top at the eave's height, its hanging face hidden) is
// found by how far it reaches past the eave line (0.22 m); the eave's own lip (0.05 m past the
// line along the whole side) is no tile end.
TEST(ComponentFinder, ATileEndSeenFromAboveIsFoundTheEavesLipIsNot) {
  const RoofModel m = truth_model(RoofForm::hip, false);
  Cloud c = roof_cloud(m, 8);
  const auto eave_at = [&](double u) { return m.height(u, -m.half_depth + 1e-9); };
  for (double u = -m.half_length + 0.5; u <= m.half_length - 0.5; u += 0.03)
    for (double w = 0.01; w <= 0.05; w += 0.02)  // the lip, dropping with the slope
      c.points.push_back((m.to_survey(Vector3d(u, -m.half_depth - w, eave_at(u) - 0.4 * w)) - c.origin).cast<float>());
  const double u0 = 1.3;
  for (double u = u0 - 0.1; u <= u0 + 0.1; u += 0.03)  // the tile end's top: 0.2 m wide, 0.22 m out
    for (double w = 0.0; w <= 0.22; w += 0.03)
      c.points.push_back((m.to_survey(Vector3d(u, -m.half_depth - w, eave_at(u) + 0.01)) - c.origin).cast<float>());
  const ComponentSearch s = find_components(c, m);
  std::vector<Vector3d> ends;
  for (const auto& f : s.components)
    if (f.label == "goutou") ends.push_back(m.to_frame(0.5 * (f.lo + f.hi)));
  ASSERT_EQ(ends.size(), 1u);
  EXPECT_NEAR(ends[0].x(), u0, 0.1);                      // within its half width
  EXPECT_NEAR(ends[0].y(), -m.half_depth - 0.11, 0.12);  // out of the −v eave
}

TEST(ComponentFinder, RowWithAMissingBeastKeepsItsSlot) {
  const RoofModel m = truth_model(RoofForm::hip, false);
  const ComponentSearch s = find_components(hip_with_row(m, {{0, 1, 3}, false}), m);
  const RidgeRow& r = row_of(s, RidgeKind::hip, 3);
  ASSERT_GE(r.ridge, 0);
  EXPECT_EQ(r.grade, 3);
  EXPECT_EQ(r.empty_slots, std::vector<int>{2});
  std::vector<std::string> labels;
  for (const auto& c : s.components)
    if (c.ridge == r.ridge) labels.push_back(c.label);
  EXPECT_EQ(labels, (std::vector<std::string>{"chuishou", "xianren", "long", "shizi"}));  // slot 3 is the lion
}

TEST(ComponentFinder, ExtraLowBumpIsNoSlotAndGradeOneRowOfTwo) {
  const RoofModel m = truth_model(RoofForm::hip, false);
  const ComponentSearch s = find_components(hip_with_row(m, {{0, 1}, true}), m);
  const RidgeRow& r = row_of(s, RidgeKind::hip, 3);
  ASSERT_GE(r.ridge, 0);
  EXPECT_EQ(r.grade, 1);
  EXPECT_EQ(r.slots, 2);
  ASSERT_FALSE(r.anomalies.empty());
  EXPECT_NE(r.anomalies.front().find("no chui shou"), std::string::npos) << r.anomalies.front();
  int on_ridge = 0;
  for (const auto& c : s.components) on_ridge += c.ridge == r.ridge;
  EXPECT_EQ(on_ridge, 3);  // immortal, dragon, chui shou; the low bump is not a component
  EXPECT_EQ(s.grade, 1);
}

// A gable-and-hip roof with nothing on its gable ridges: each one's missing chui shou is said.
TEST(ComponentFinder, AGableRidgeWithNoChuiShouIsSaid) {
  const RoofModel m = truth_model(RoofForm::gable_hip, false);
  const ComponentSearch s = find_components(roof_cloud(m, 8), m);
  int gables = 0, said = 0;
  for (const RidgeLine& r : ridge_lines(m)) gables += r.kind == RidgeKind::gable && !r.carries_row;
  for (const auto& a : s.anomalies) said += a.rfind("gable ridge ", 0) == 0 && a.find(": no chui shou") != std::string::npos;
  EXPECT_EQ(gables, 4);
  EXPECT_EQ(said, gables);
  for (const auto& c : s.components) EXPECT_NE(c.category, Category::chui_shou) << c.slot;
}

// A dense row (ten beasts 0.3 m long on a 0.42 m pitch) covers most of the hip: its beasts' tops
// are the most common stretch top, but the solid is the lowest surface seen all along, so the
// crest is still the solid's top and every beast a slot.
TEST(ComponentFinder, CrestUnderADenseRowIsTheSolidNotTheBeasts) {
  const RoofModel m = truth_model(RoofForm::hip, false);
  RowCase rc{{0, 1, 2, 3, 4, 5, 6, 7, 8, 9}};
  rc.beast_len = 0.3;
  const ComponentSearch s = find_components(hip_with_row(m, rc), m);
  const RidgeRow& r = row_of(s, RidgeKind::hip, 11);
  ASSERT_GE(r.ridge, 0);
  EXPECT_NEAR(r.crest_height_m, 0.35, 0.02);
  EXPECT_EQ(r.grade, 9);
  int chui = 0;
  for (const auto& c : s.components) chui += c.ridge == r.ridge && c.category == Category::chui_shou;
  EXPECT_EQ(chui, 1);
}

// The innermost bump the size of the row's beasts is a beast: the chui shou behind it was not
// seen (under the upper eave of a double-eave hall), which is said, and the row keeps the bump.
TEST(ComponentFinder, AnInnermostBumpLikeTheBeastsIsNoChuiShou) {
  const RoofModel m = truth_model(RoofForm::hip, false);
  RowCase rc{{0, 1, 2, 3}};
  rc.chui_like_beast = true;
  const ComponentSearch s = find_components(hip_with_row(m, rc), m);
  const RidgeRow& r = row_of(s, RidgeKind::hip, 5);
  ASSERT_GE(r.ridge, 0);
  EXPECT_EQ(r.grade, 4);
  bool said = false;
  for (const auto& a : r.anomalies) said = said || a.find("no chui shou seen behind the row") != std::string::npos;
  EXPECT_TRUE(said);
  for (const auto& c : s.components)
    if (c.ridge == r.ridge) {
      EXPECT_NE(c.category, Category::chui_shou) << c.slot;
    }
}

// A gable ridge stands on the verge of the slopes: from the gable foot up to the main ridge's
// height, not at the skirt's height beyond the gable — whichever way the gable's place rounds
// (so many gable runs, a centimetre apart).
// A ridge component's base is level (on a seat on a sloping ridge): its floor is the crest under
// its high end, its box starts there, and the crop keeps the solid's top and the seat's foot out.
TEST(ComponentFinder, ARidgeComponentsFloorIsTheCrestUnderItsHighEnd) {
  const RoofModel m = truth_model(RoofForm::hip, false);
  RowCase rc{{0, 1, 2}};
  rc.seats = true;
  const ComponentSearch s = find_components(hip_with_row(m, rc), m);
  const RidgeRow& r = row_of(s, RidgeKind::hip, 3);
  ASSERT_GE(r.ridge, 0);
  const RidgeLine hip = ridge_lines(m, 0.05)[std::size_t(r.ridge)];
  int floored = 0;
  for (const auto& c : s.components) {
    if (c.ridge != r.ridge) continue;
    ASSERT_TRUE(c.floor_z.has_value()) << c.slot;
    // The crest at the bump's high end: its high end's place along the ridge from the box (the
    // points step 1.5 cm along the ridge; the crest is fitted within a centimetre).
    double hi_s = 0;
    for (double t = 0; t < hip.length(); t += 0.005) {
      const Vector3d p = m.to_survey(hip.at(t));
      if (p.x() >= c.lo.x() - 0.01 && p.x() <= c.hi.x() + 0.01 && p.y() >= c.lo.y() - 0.01 && p.y() <= c.hi.y() + 0.01) hi_s = t;
    }
    const double crest_z = m.to_survey(hip.at(hi_s) + Vector3d(0, 0, 0.35)).z();
    EXPECT_NEAR(*c.floor_z, crest_z, 0.02) << c.slot;
    EXPECT_GE(c.lo.z(), *c.floor_z) << c.slot;  // the seat's sides under it are not the component
    ++floored;
  }
  EXPECT_EQ(floored, 4);  // chui shou and the row of three
}

TEST(RoofModel, GableRidgesRunUpTheVergeToTheMainRidge) {
  RoofModel m = truth_model(RoofForm::gable_hip, false);
  for (int k = 0; k <= 60; ++k) {
    m.gable_run = 1.9 + 0.01 * k;
    SCOPED_TRACE(m.gable_run);
    int gables = 0;
    for (const RidgeLine& r : ridge_lines(m)) {
      if (r.kind == RidgeKind::main) {
        EXPECT_NEAR(r.points.front().z(), m.eave_z + m.rise, 1e-9);
        EXPECT_NEAR(r.points.back().z(), m.eave_z + m.rise, 1e-9);
      }
      if (r.kind != RidgeKind::gable) continue;
      ++gables;
      const double foot_t = m.gable_run / m.end_run;  // the skirt's height fraction at the gable
      EXPECT_NEAR(r.points.front().z(), m.eave_z + m.rise * lift_profile(foot_t, m.concavity), 1e-6);
      EXPECT_NEAR(r.points.back().z(), m.eave_z + m.rise, 1e-9);
      for (std::size_t i = 1; i < r.points.size(); ++i) EXPECT_GT(r.points[i].z(), r.points[i - 1].z());
    }
    EXPECT_EQ(gables, 4);
  }
}

// Ridge solids stand on the creases: every crease under a solid costs the fit the same, and the
// gable foot is the middle of that plateau, not its outer edge (a solid's half width off). The
// tolerance is one step of the crease grid: (0.7 × end run − 0.1 × half depth) / 40.
TEST(RoofFit, GableFootUnderItsRidgeSolidIsItsMiddle) {
  const RoofModel t = truth_model(RoofForm::gable_hip, false);
  Cloud c = roof_cloud(t, 4);
  add_ridge_solids(c, t, 0.0, false);
  const RoofFit f = fit_roof(c);
  ASSERT_EQ(f.status, RoofFitStatus::found) << f.reason;
  ASSERT_EQ(f.model.form, RoofForm::gable_hip) << f.reason;
  EXPECT_NEAR(f.model.gable_run, t.gable_run, (0.7 * t.end_run - 0.1 * t.half_depth) / 40);
}

// The quantile line: under a cloud of tops (a solid's crest seen between beasts, the beasts' tops
// 0.3 m higher on 60 % of the stretches), the 0.2 line runs along the crest, slope and all.
TEST(RobustLine, QuantileLineRunsUnderTheShare) {
  std::vector<Eigen::Vector2d> xy;
  for (int i = 0; i < 200; ++i) {
    const double x = 0.05 * i, crest = 0.35 + 0.02 * x;
    xy.emplace_back(x, i % 5 < 3 ? crest + 0.3 : crest);
  }
  const RobustLine q = quantile_line(xy, 0.2, 0.1, 0.0025);
  ASSERT_TRUE(q.ok);
  EXPECT_NEAR(q.b, 0.02, 0.0025 / 2);  // on the slope grid
  EXPECT_NEAR(q.at(5.0), 0.35 + 0.1, 0.0025 * 5);
  EXPECT_FALSE(quantile_line({{0, 1}, {1, 2}}, 0.2, 0.1, 0.0025).ok);  // fewer than min_samples
  EXPECT_FALSE(quantile_line(xy, 1.0, 0.1, 0.0025).ok);                // no share strictly inside (0, 1)
}

// The heading out of the roof: an eave tile end with the slope rising behind it faces away from
// the slope (the grid is symmetric about it: no sideways part); a finial on an apex, the roof
// falling away all round, and a component with too little roof seen have none.
TEST(OutwardHeading, EaveFacesOffTheSlopeAnApexHasNone) {
  Cloud c;
  c.origin = Vector3d(500000, 4400000, 50);
  for (int i = -60; i <= 60; ++i)
    for (int j = 0; j <= 60; ++j) c.points.emplace_back(float(0.05 * i), float(0.05 * j), float(0.5 * 0.05 * j));
  for (double z = -4; z < -0.6; z += 0.05) c.points.emplace_back(0.0f, 0.5f, float(z));  // the wall under the eave
  const auto out = outward_heading(c, c.origin);
  ASSERT_TRUE(out);
  EXPECT_NEAR(out->x(), 0.0, 1e-9);
  EXPECT_NEAR(out->y(), -1.0, 1e-9);
  EXPECT_EQ(out->z(), 0.0);
  Cloud apex;
  apex.origin = c.origin;
  for (int i = -60; i <= 60; ++i)
    for (int j = -60; j <= 60; ++j) apex.points.emplace_back(float(0.05 * i), float(0.05 * j), float(-0.5 * 0.05 * std::max(std::abs(i), std::abs(j))));
  EXPECT_FALSE(outward_heading(apex, apex.origin));
  Cloud sparse;
  sparse.origin = c.origin;
  for (int j = 10; j < 20; ++j) sparse.points.emplace_back(0.0f, float(0.05 * j), 0.0f);
  EXPECT_FALSE(outward_heading(sparse, sparse.origin));
}

TEST(RoofFinder, TooSparseSaysTheSpacings) {
  const RoofModel t = truth_model(RoofForm::hip, false);
  RoofFinderSettings st;
  st.smallest_component_m = 0.1;  // needs 0.02 m, the cloud has about kSpacing
  const RoofFinding f = find_roof(roof_cloud(t, 6), st);
  EXPECT_EQ(f.status, RoofFindingStatus::too_sparse);
  EXPECT_NE(f.reason.find("needs 0.020 m"), std::string::npos) << f.reason;
}

// The same cloud gives the same roof.json at any thread count (the seconds aside).
void expect_same_at_one_and_two_threads(const Cloud& cloud) {
  nlohmann::ordered_json one, two;
  tbb::task_arena(1).execute([&] { one = roof_finding_json(find_roof(cloud)); });
  tbb::task_arena(2).execute([&] { two = roof_finding_json(find_roof(cloud)); });
  one.erase("seconds");
  two.erase("seconds");
  EXPECT_EQ(one.dump(), two.dump());
}

TEST(RoofFinder, SameResultAtAnyThreadCount) {
  expect_same_at_one_and_two_threads(hip_with_row(truth_model(RoofForm::hip, false), {{0, 1, 2}, false}));
  expect_same_at_one_and_two_threads(roof_cloud(truth_model(RoofForm::gable_hip, true), 8));
}

// End to end: a synthetic building with its detections withheld (building.toml names only the
// cloud) runs from the cloud alone; a ground plane fails with "no roof found" and exit 65. The
// dense survey without trees: the finder on realistic surveys is measured by perf/roof_bench.
// A synthetic round-ridge hall (卷棚: no main ridge, no wen shou) is told from a flush gable by
// its cloud alone, and its finder looks for no wen shou.
TEST(RoofCli, ARoundRidgeHallIsSGAFlushGableIsNot) {
  const jishou::test::TempDir tmp;
  for (const char* type : {"SG", "SF"}) {
    SCOPED_TRACE(type);
    const fs::path d = tmp.path() / type;
    ASSERT_EQ(jishou::test::run_cli(fmt::format("synth --roof-type {} --grade 1 --seed 8 --id hall --out '{}'", type, d.string())).exit_code, 0);
    const auto truth = nlohmann::json::parse(std::ifstream(d / "truth.json"));
    int wen = 0;
    for (const auto& c : truth["components"]) wen += c["class"] == "wenshou";
    EXPECT_EQ(wen, std::string(type) == "SG" ? 0 : 2);
    const jishou::test::CliResult r = jishou::test::run_cli(fmt::format("roof '{}' --out '{}' --json", (d / "scan.ply").string(), (d / "roof").string()));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto roof = nlohmann::json::parse(std::ifstream(d / "roof/roof.json"));
    EXPECT_EQ(roof["roof"]["roof_type"], type) << roof["reason"];
    int main_ridges = 0;
    for (const auto& ri : roof["roof"]["ridges"]) main_ridges += ri["kind"] == "main";
    EXPECT_EQ(main_ridges, std::string(type) == "SG" ? 0 : 1);
  }
}

TEST(RoofCli, CloudOnlyBuildingRunsEndToEnd) {
  const jishou::test::TempDir tmp;
  const fs::path dir = tmp.path();
  ASSERT_EQ(jishou::test::run_cli(fmt::format("synth --roof-type SP --grade 1 --seed 3 --survey close --no-clutter --id hall --out '{}/src'",
                                              dir.string())).exit_code, 0);
  fs::create_directories(dir / "hall");
  fs::copy_file(dir / "src/scan.ply", dir / "hall/scan.ply");
  std::ofstream(dir / "hall/building.toml") << "name = \"hall\"\ncloud = \"scan.ply\"\ntruth = \"../src/truth.json\"\n";
  const jishou::test::CliResult r = jishou::test::run_cli(fmt::format("run '{}/hall' --out '{}/out' --json", dir.string(), dir.string()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto pj = nlohmann::json::parse(std::ifstream(dir / "out/hall/placements.json"));
  EXPECT_EQ(pj["detections_from"], "cloud");
  EXPECT_EQ(pj["roof_type"], "SP");
  EXPECT_EQ(pj["grade"], 1);
  const auto& acc = pj["accuracy"];
  EXPECT_EQ(acc["false_placements"], 0) << acc.dump();
  EXPECT_EQ(acc["misplaced"], 0) << acc.dump();
  // Measured: 19 of 21 (16 before the crop floors, when the beasts' boxes and crops took in their
  // seat blocks and the ridge's top and five fits ran to the scale bound); the bound leaves two.
  EXPECT_GE(acc["placed_within_lod300"].get<int>(), int(0.8 * acc["truth_components"].get<int>())) << acc.dump();
  EXPECT_TRUE(fs::exists(dir / "out/hall/roof.json"));
  EXPECT_TRUE(fs::exists(dir / "out/hall/cloud_detections.json"));
  {  // every ridge and corner component carries its heading: horizontal, unit, out of the building
    const auto cd = nlohmann::json::parse(std::ifstream(dir / "out/hall/cloud_detections.json"));
    int faced = 0;
    for (const auto& d : cd["detections"]) {
      if (d["class"] == "baoding") continue;
      ASSERT_TRUE(d.contains("facing")) << d.dump();
      const Eigen::Vector3d f(d["facing"][0].get<double>(), d["facing"][1].get<double>(), d["facing"][2].get<double>());
      EXPECT_NEAR(f.norm(), 1.0, 1e-9);
      EXPECT_EQ(f.z(), 0.0);
      const Eigen::Vector3d mid(0.5 * (d["box"]["min"][0].get<double>() + d["box"]["max"][0].get<double>()),
                                0.5 * (d["box"]["min"][1].get<double>() + d["box"]["max"][1].get<double>()), 0);
      const Eigen::Vector3d centre(pj["survey_offset"][0].get<double>(), pj["survey_offset"][1].get<double>(), 0);
      EXPECT_GT(f.dot(mid - centre), 0) << d.dump();  // a pyramid's every component faces away from its apex
      ++faced;
    }
    EXPECT_GT(faced, 10);
  }
  {  // roof.glb holds the fitted roof body beside the components: its JSON chunk names the node
    std::ifstream glb(dir / "out/hall/roof.glb", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(glb)), std::istreambuf_iterator<char>());
    ASSERT_GT(bytes.size(), 20u);
    std::uint32_t json_len = 0;
    std::memcpy(&json_len, bytes.data() + 12, 4);
    const auto g = nlohmann::json::parse(bytes.substr(20, json_len));
    bool roof_node = false;
    for (const auto& n : g["nodes"]) roof_node = roof_node || n.value("name", "") == "roof";
    EXPECT_TRUE(roof_node);
  }

  fs::create_directories(dir / "flat");
  std::ofstream ply(dir / "flat/scan.xyz");
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 100; ++j) ply << 500000 + 0.1 * i << " " << 4400000 + 0.1 * j << " 50\n";
  ply.close();
  std::ofstream(dir / "flat/building.toml") << "name = \"flat\"\ncloud = \"scan.xyz\"\n";
  const jishou::test::CliResult f = jishou::test::run_cli(fmt::format("run '{}/flat' --out '{}/out2' --json", dir.string(), dir.string()));
  EXPECT_EQ(f.exit_code, 65) << f.err;
  EXPECT_NE(f.out.find("no roof found"), std::string::npos) << f.out;
  const jishou::test::CliResult g = jishou::test::run_cli(fmt::format("roof '{}/flat/scan.xyz'", dir.string()));
  EXPECT_EQ(g.exit_code, 65);
  EXPECT_NE(g.err.find("ground plane"), std::string::npos) << g.err;
}

}  // namespace

// A ridge beast on a hip faces down it, out of the roof (zou shou and chui shou given without a
// heading take it from the cloud): the hip rises behind it and both slopes fall away beside it
// alike, so the heading is the hip's outward plan direction up to the slopes' sampling jitter.
TEST(OutwardHeading, ABeastOnAHipFacesDownIt) {
  const RoofModel m = truth_model(RoofForm::hip, false);
  const Cloud c = roof_cloud(m, 11);
  int hips = 0, headings = 0;
  for (const RidgeLine& r : ridge_lines(m, 0.05)) {
    if (r.kind != RidgeKind::hip) continue;
    for (const double s : {1.0, 2.0, 3.0}) {
      Vector3d d;
      const Vector3d seat = r.at(s, &d);
      const auto out = outward_heading(c, m.to_survey(seat + Vector3d(0, 0, 0.2)));
      if (!out) continue;
      ++headings;
      const Vector3d down = -(m.to_survey(seat + d) - m.to_survey(seat)).cwiseProduct(Vector3d(1, 1, 0)).normalized();
      EXPECT_GT(out->dot(down), std::cos(10 * M_PI / 180)) << "hip " << hips << " at " << s << " m";
    }
    ++hips;
  }
  EXPECT_EQ(hips, 4);
  EXPECT_GE(headings, 11);  // one spot may lie in the cloud's occluded patch
}

// A ridge running into a beast's box (a wen shou's mouth takes the main ridge): the ridge's points
// repeat along it beyond the box, the beast's above it do not. Every ridge point in the crop is
// found, along +x (the ridge leaves the box there), and none of the beast's; a crop with the beast
// alone has no ridge.
TEST(RidgeRunIn, TheRidgeIntoABeastIsMaskedAndTheBeastKept) {
  const Vector3d origin(500000, 4400000, 50);
  constexpr double kStep = 0.02, kTop = 0.3, kHalfWidth = 0.1;
  Cloud around, beast;
  around.origin = beast.origin = origin;
  for (double x = 0.3; x <= 2.0; x += kStep)  // the ridge: top and sides, from inside the box out past it
    for (double y = -kHalfWidth; y <= kHalfWidth + 1e-9; y += kStep) around.points.emplace_back(float(x), float(0.5 + y), float(kTop));
  for (double x = 0.3; x <= 2.0; x += kStep)
    for (double z = 0; z < kTop; z += kStep)
      for (const double y : {-kHalfWidth, kHalfWidth}) around.points.emplace_back(float(x), float(0.5 + y), float(z));
  for (double a = 0; a < M_PI; a += 0.1)  // the beast: a ball over the ridge, inside the box
    for (double b = 0; b < 2 * M_PI; b += 0.1)
      beast.points.emplace_back(float(0.5 + 0.2 * std::sin(a) * std::cos(b)), float(0.5 + 0.2 * std::sin(a) * std::sin(b)),
                                float(0.72 + 0.2 * std::cos(a)));
  const Vector3d lo = origin, hi = origin + Vector3d(1, 1, 1);
  Cloud crop = beast;
  std::size_t ridge_in_box = 0;
  for (const auto& p : around.points)
    if (p.x() <= 1.0f) crop.points.push_back(p), ++ridge_in_box;
  for (const auto& p : beast.points) around.points.push_back(p);
  const RidgeRunIn r = find_ridge_run_in(crop, around, lo, hi, 1.5 * kStep);
  ASSERT_TRUE(r.direction);
  EXPECT_NEAR(r.direction->x(), 1.0, 1e-12);
  EXPECT_EQ(r.count, ridge_in_box);
  for (std::size_t i = 0; i < beast.size(); ++i) EXPECT_FALSE(r.on_ridge[i]) << "beast point " << i;
  EXPECT_EQ(without_ridge(crop, r).size(), beast.size());
  const RidgeRunIn none = find_ridge_run_in(beast, beast, lo, hi, 1.5 * kStep);
  EXPECT_FALSE(none.direction);
  EXPECT_EQ(none.count, 0u);
  EXPECT_EQ(without_ridge(beast, none).size(), beast.size());
}
