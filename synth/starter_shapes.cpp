// Builders of the starter templates' shapes (see starter_shapes.hpp). Units are arbitrary here
// (a beast is about 1 high); starter_library.cpp scales each shape to its rule and real size.
#include "synth/starter_shapes.hpp"

#include <cmath>
#include <numbers>

namespace jishou::starter {
namespace {
using namespace shapes;
constexpr double kPi = std::numbers::pi;

double U(CounterRng& r, double a, double b) { return a + (b - a) * r.uniform(); }
double side(CounterRng& r) { return r.uniform() < 0.5 ? -1.0 : 1.0; }
// A side, then a magnitude in [a, b) (drawn in that order).
double signed_U(CounterRng& r, double a, double b) {
  const double s = side(r);
  return s * U(r, a, b);
}

// Places part `p` (built about its own origin) scaled by s, rotated by R, at t.
Part placed(Part p, double s, const M3& R, const V3& t) {
  p.transform(R * s, t);
  return p;
}

Part sq(const V3& radii, double e_lat, double e_lon, int n_lat, int n_lon) {
  Superquadric s;
  s.radii = radii;
  s.e_lat = e_lat;
  s.e_lon = e_lon;
  s.n_lat = n_lat;
  s.n_lon = n_lon;
  return superquadric(s);
}

// A tapering tube through control points (horns, tails, whiskers, plumes).
Part taper(const std::vector<V3>& ctrl, double r0, double r1, int stations = 14, int segments = 10,
           const Section* section = nullptr) {
  const Section sec = section ? *section : ellipse_section(segments);
  return tube(curve(ctrl, stations), [=](double s) { const double r = r0 + (r1 - r0) * s; return V2(r, r); }, sec);
}

// A flat fin or wing plate: a thin superquadric with ridges (feathers, fin rays) across it.
Part fin(const V3& radii, int rays, double ray_depth) {
  Superquadric s;
  s.radii = radii;
  s.e_lat = 0.6;
  s.e_lon = 0.8;
  s.n_lat = 14;
  s.n_lon = 36;
  s.bump = [=](double, double lon) { return ray_depth * std::cos(rays * lon); };
  return superquadric(s);
}

// ---------------------------------------------------------------------------------------------
// Beast head: skull about the origin (radius ~0.5), facing +x.
struct HeadStyle {
  double skull = 1.0, snout_len = 1.0, snout_w = 1.0, jaw_open = 0.3;
  enum Horns { none, antlers, ox, single } horns = none;
  enum Ears { no_ears, pointed, round, fins } ears = pointed;
  bool mane = false, whiskers = false, beard = false, fangs = false, flame_mane = false, bumpy = false;
  double horn_len = 1.0;
};

Part beast_head(const HeadStyle& h, CounterRng& rng) {
  Part p;
  Superquadric skull;
  skull.radii = V3(0.5, 0.42, 0.45) * h.skull;
  skull.e_lat = 0.9;
  skull.e_lon = 0.85;
  skull.n_lat = 14;
  skull.n_lon = 28;
  if (h.bumpy) skull.bump = [](double lat, double lon) { return 0.035 * std::sin(5 * lat) * std::cos(7 * lon); };
  p.append(superquadric(skull));
  const double L = h.snout_len;
  const double snout_x = 0.32 * h.skull + 0.3 * L;
  p.append(sq(V3(0.32 * L, 0.27 * h.snout_w, 0.2), 0.7, 0.7, 10, 20).translate(V3(snout_x, 0, -0.1)));
  // Lower jaw hinged under the skull, opened by jaw_open.
  p.append(sq(V3(0.3 * L, 0.22 * h.snout_w, 0.07), 0.7, 0.8, 8, 20)
               .translate(V3(0.3 * L, 0, 0))
               .transform(rot_y(h.jaw_open), V3(0.15, 0, -0.3)));
  const double tip = snout_x + 0.3 * L;
  for (double s : {-1.0, 1.0}) {
    p.append(ellipsoid(V3(tip, s * 0.1 * h.snout_w, -0.02), V3(0.05, 0.045, 0.04), 8, 12));   // nostril
    p.append(ellipsoid(V3(0.3 * h.skull, s * 0.27 * h.skull, 0.13), V3(0.07, 0.06, 0.08), 10, 16));  // eye
    p.append(placed(ellipsoid(V3::Zero(), V3(0.15, 0.05, 0.045), 8, 16), 1.0, rot_x(s * 0.35),
                    V3(0.27 * h.skull, s * 0.25 * h.skull, 0.25 * h.skull)));  // brow
  }
  if (h.fangs) {  // the left fang longer than the right
    p.append(rod(V3(tip - 0.08, 0.12, -0.2), V3(tip - 0.06, 0.13, -0.38), 0.03, 0.005, 10, 5));
    p.append(rod(V3(tip - 0.08, -0.12, -0.2), V3(tip - 0.07, -0.12, -0.3), 0.03, 0.005, 10, 5));
  }
  switch (h.ears) {
    case HeadStyle::pointed:
      for (double s : {-1.0, 1.0}) {
        const double tilt = U(rng, 0.1, 0.6);
        const V3 base(-0.08, s * 0.3 * h.skull, 0.3 * h.skull);
        p.append(rod(base, base + V3(-0.18, s * 0.22 * std::cos(tilt), 0.3 * std::sin(tilt) + 0.08), 0.07, 0.01, 12, 6));
      }
      break;
    case HeadStyle::round:
      for (double s : {-1.0, 1.0})
        p.append(placed(ellipsoid(V3::Zero(), V3(0.05, 0.11, 0.13), 8, 16), 1.0, rot_x(s * U(rng, 0.2, 0.7)),
                        V3(-0.08, s * 0.38 * h.skull, 0.22 * h.skull)));
      break;
    case HeadStyle::fins:
      for (double s : {-1.0, 1.0})
        p.append(placed(fin(V3(0.2, 0.02, 0.12), 5, 0.06), 1.0, rot_z(s * 0.5) * rot_y(-U(rng, 0.3, 0.8)),
                        V3(-0.25, s * 0.35 * h.skull, 0.15)));
      break;
    case HeadStyle::no_ears: break;
  }
  const double hl = h.horn_len;
  switch (h.horns) {
    case HeadStyle::antlers:
      for (double s : {-1.0, 1.0}) {
        const double k = hl * U(rng, 0.85, 1.15);
        std::vector<V3> main = {V3(-0.1, s * 0.18, 0.35), V3(-0.3, s * 0.28, 0.6 * k), V3(-0.62 * k, s * 0.35, 0.75 * k)};
        p.append(taper(main, 0.07, 0.015));
        const V3 mid = curve(main, 5)[2];
        p.append(taper({mid, mid + V3(0.05, s * 0.05, 0.2 * k), mid + V3(0.0, s * 0.1, 0.32 * k)}, 0.04, 0.01, 8));
      }
      break;
    case HeadStyle::ox:
      for (double s : {-1.0, 1.0}) {
        const double k = hl * U(rng, 0.9, 1.1);
        p.append(taper({V3(-0.1, s * 0.3, 0.3), V3(-0.12, s * 0.62 * k, 0.38), V3(0.05, s * 0.78 * k, 0.7 * k)}, 0.09,
                       0.012, 14, 12));
      }
      break;
    case HeadStyle::single: {
      const double lean = U(rng, 0.06, 0.14);  // towards +y: a one-sided detail
      p.append(taper({V3(0.12, 0, 0.38), V3(0.05, lean * 0.5, 0.7 * hl), V3(0.22, lean, 0.95 * hl)}, 0.08, 0.01, 14, 12));
      break;
    }
    case HeadStyle::none: break;
  }
  if (h.mane) {  // ring of curls around the back of the head, one gap on a random side
    const int n = 13;
    const int gap = int(rng.below(n));
    for (int k = 0; k < n; ++k) {
      if (k == gap) continue;
      const double a = 2 * kPi * k / n;
      const double r = 0.13 * U(rng, 0.8, 1.2);
      Superquadric c;
      c.radii = V3(r, r, r);
      c.n_lat = 8;
      c.n_lon = 14;
      c.bump = [](double lat, double lon) { return 0.12 * std::sin(3 * lon + 2 * lat); };
      p.append(superquadric(c).translate(V3(-0.28, 0.5 * std::cos(a), 0.5 * std::sin(a) - 0.05)));
    }
  }
  if (h.flame_mane) {  // flames streaming back, longer on one side
    const Section star = star_section(18, 5, 0.35);
    const double bias = side(rng);
    for (int k = 0; k < 5; ++k) {
      const double a = -0.9 + 1.8 * k / 4;
      const double len = 0.55 + 0.2 * bias * a;
      const V3 b(-0.3, 0.35 * std::sin(a), 0.2 + 0.2 * std::cos(a));
      p.append(taper({b, b + V3(-0.3 * len, 0.25 * std::sin(a) * len, 0.2 * len),
                      b + V3(-0.55 * len, 0.3 * std::sin(a) * len, 0.45 * len)},
                     0.09, 0.01, 12, 18, &star));
    }
  }
  if (h.whiskers) {  // left whisker sweeps up, right one down
    p.append(taper({V3(tip - 0.05, 0.2, -0.05), V3(tip - 0.2, 0.45, 0.05), V3(tip - 0.5, 0.6, 0.3)}, 0.03, 0.006, 12, 8));
    p.append(taper({V3(tip - 0.05, -0.2, -0.05), V3(tip - 0.25, -0.45, -0.2), V3(tip - 0.45, -0.55, -0.45)}, 0.03,
                   0.006, 12, 8));
  }
  if (h.beard)
    p.append(taper({V3(0.2, 0, -0.4), V3(0.1, 0.03, -0.6), V3(-0.05, 0.08, -0.75)}, 0.08, 0.015, 12, 12));
  return p;
}

// The ridge-cap tile every ridge beast sits on: a barrel tile on a thin slab, along x.
Part ridge_plinth(double length, double radius) {
  Part p;
  p.append(sq(V3(length * 0.55, radius * 1.25, 0.035), 0.25, 0.25, 8, 32).translate(V3(0, 0, 0.035)));
  std::vector<V3> path;
  for (int i = 0; i < 6; ++i) path.push_back(V3(-length / 2 + length * i / 5.0, 0, 0.07 + 0.35 * radius));
  p.append(tube(path, [=](double) { return V2(radius, radius); }, d_section(32), V3::UnitY()));
  return p;
}

// ---------------------------------------------------------------------------------------------
// Seated four-legged ridge beast, about 1 high, on a ridge plinth, facing +x.
struct QuadStyle {
  HeadStyle head;
  double body_r = 0.1, head_scale = 0.24, neck_len = 1.0, lean = 0.0;
  enum Tail { bushy, curl, fish, flame } tail = bushy;
  bool wings = false, spikes = false, scales = false, horse_mane = false, leg_flames = false, fins_for_legs = false;
  bool ball = false;  // the raised paw rests on a ball (lion)
};

Part seated_quadruped(const QuadStyle& q, CounterRng& rng) {
  Part p;
  p.append(ridge_plinth(0.7, 0.17));
  const double z0 = 0.24;
  const double yaw = signed_U(rng, 0.25, 0.6);
  const double pitch = U(rng, -0.15, 0.2);
  const int raised = rng.uniform() < 0.75 ? (rng.uniform() < 0.5 ? -1 : 1) : 0;  // side of a raised paw
  const double tail_side = side(rng);
  // Haunches and hind feet.
  for (double s : {-1.0, 1.0}) {
    p.append(ellipsoid(V3(-0.12, s * 0.11, z0 + 0.1), V3(0.15, 0.08, 0.12) * U(rng, 0.95, 1.05), 10, 20));
    p.append(ellipsoid(V3(0.0, s * 0.13, z0 + 0.025), V3(0.07, 0.04, 0.03), 8, 16));
  }
  // Body from hip to chest.
  const V3 hip(-0.12, 0, z0 + 0.12), chest(0.05 + q.lean, 0, z0 + 0.46);
  const Section body_sec = q.scales ? star_section(28, 7, 0.08) : ellipse_section(22);
  const double br = q.body_r;
  p.append(tube(curve({hip, V3(-0.06, 0, z0 + 0.3), chest}, 14),
                [=](double s) { return V2(br * (1.05 + 0.15 * std::sin(kPi * s)), br * (0.9 + 0.1 * std::sin(kPi * s))); },
                body_sec, V3::UnitY()));
  // Front legs (or pectoral fins), one paw possibly raised.
  for (double s : {-1.0, 1.0}) {
    const V3 shoulder(0.07 + q.lean, s * 0.08, z0 + 0.38);
    if (q.fins_for_legs) {
      p.append(placed(fin(V3(0.18, 0.02, 0.08), 6, 0.07), 1.0, rot_z(s * 0.4) * rot_y(s > 0 ? 0.9 : 0.5),
                      shoulder + V3(0.05, s * 0.06, -0.1)));
      continue;
    }
    const bool up = raised != 0 && s == double(raised);
    const V3 paw = up ? V3(0.24 + q.lean, s * 0.1, z0 + 0.22) : V3(0.13 + q.lean, s * 0.08, z0 + 0.03);
    const V3 knee = up ? V3(0.2 + q.lean, s * 0.1, z0 + 0.3) : V3(0.12 + q.lean, s * 0.085, z0 + 0.2);
    p.append(taper({shoulder, knee, paw}, 0.045, 0.035, 10, 14));
    p.append(ellipsoid(paw + V3(0.02, 0, -0.01), V3(0.06, 0.045, 0.03), 8, 16));
    if (up && q.ball) {
      Superquadric b;
      b.radii = V3(0.09, 0.09, 0.09);
      b.n_lat = 12;
      b.n_lon = 24;
      b.bump = [](double lat, double lon) { return 0.06 * std::cos(4 * lat) * std::cos(6 * lon); };  // brocade ribbons
      p.append(superquadric(b).translate(V3(0.26 + q.lean, s * 0.12, z0 + 0.09)));
    }
    if (q.leg_flames)
      p.append(taper({knee, knee + V3(-0.1, s * 0.03, 0.02), knee + V3(-0.16, s * 0.05, 0.1)}, 0.03, 0.005, 8, 10));
  }
  // Neck and head.
  const V3 head_pos(0.13 + q.lean, 0, z0 + 0.66 + 0.04 * (q.neck_len - 1));
  p.append(tube(curve({chest - V3(0.02, 0, 0.04), (chest + head_pos) / 2 + V3(0.0, 0, 0.02), head_pos - V3(0.03, 0, 0.05)}, 10),
                [=](double s) { return V2(br * (0.85 - 0.2 * s), br * (0.85 - 0.2 * s)); }, ellipse_section(18), V3::UnitY()));
  p.append(placed(beast_head(q.head, rng), q.head_scale, rot_z(yaw) * rot_y(-pitch), head_pos));
  if (q.horse_mane)
    for (int k = 0; k < 5; ++k) {
      const V3 at = chest + (head_pos - chest) * (k / 4.0) + V3(-0.07, 0, 0.02);
      p.append(placed(fin(V3(0.05, 0.015, 0.05), 4, 0.08), 1.0, rot_z(0.15 * k * tail_side), at));
    }
  if (q.spikes)
    for (int k = 0; k < 6; ++k) {
      const V3 at = hip + (chest - hip) * (k / 5.0) + V3(-0.1, 0, 0.06);
      p.append(rod(at, at + V3(-0.06, 0, 0.07 + 0.01 * k), 0.025, 0.003, 10, 4));
    }
  if (q.wings)
    for (double s : {-1.0, 1.0}) {
      const double spread = s > 0 ? U(rng, 0.2, 0.4) : U(rng, 0.55, 0.8);  // unequal spread
      p.append(placed(fin(V3(0.2, 0.02, 0.09), 7, 0.08), 1.0, rot_z(-s * spread) * rot_y(-0.7),
                      V3(-0.08, s * 0.12, z0 + 0.42)));
    }
  // Tail on one side.
  const double ts = tail_side;
  const V3 t0(-0.24, 0, z0 + 0.08);
  switch (q.tail) {
    case QuadStyle::bushy: {
      std::vector<V3> c = {t0, V3(-0.33, ts * 0.05, z0 + 0.25), V3(-0.3, ts * 0.12, z0 + 0.45), V3(-0.2, ts * 0.16, z0 + 0.52)};
      p.append(taper(c, 0.035, 0.02, 14, 12));
      Superquadric tuft;
      tuft.radii = V3(0.08, 0.06, 0.07);
      tuft.n_lat = 10;
      tuft.n_lon = 20;
      tuft.bump = [](double lat, double lon) { return 0.15 * std::sin(4 * lon) * std::cos(lat); };
      p.append(superquadric(tuft).translate(c.back()));
      break;
    }
    case QuadStyle::curl: {
      auto s = spiral(V3(-0.3, ts * 0.1, z0 + 0.35), V3(0, 0, 1), V3(-1, 0, 0), 0.12, 0.03, 1.3, 24);
      s.insert(s.begin(), t0);
      p.append(taper(s, 0.04, 0.012, 36, 12));
      break;
    }
    case QuadStyle::fish: {
      std::vector<V3> c = {t0, V3(-0.32, ts * 0.06, z0 + 0.2), V3(-0.3, ts * 0.1, z0 + 0.4)};
      p.append(taper(c, 0.05, 0.025, 12, 14));
      p.append(placed(fin(V3(0.12, 0.015, 0.1), 8, 0.1), 1.0, rot_y(-0.6) * rot_z(ts * 0.3), c.back() + V3(0, 0, 0.08)));
      break;
    }
    case QuadStyle::flame: {
      const Section star = star_section(20, 5, 0.3);
      std::vector<V3> c = {t0, V3(-0.34, ts * 0.04, z0 + 0.18), V3(-0.33, ts * 0.12, z0 + 0.42), V3(-0.25, ts * 0.18, z0 + 0.55)};
      p.append(taper(c, 0.045, 0.01, 18, 20, &star));
      break;
    }
  }
  return p;
}

// The immortal riding a hen-phoenix: bird below, seated robed figure above, one arm raised.
Part immortal(CounterRng& rng) {
  Part p;
  p.append(ridge_plinth(0.7, 0.17));
  const double z0 = 0.24;
  const auto body = draw_zyx([&] { return U(rng, 0.85, 1.15); });
  p.append(ellipsoid(V3(0, 0, z0 + 0.12), V3(0.22 * body[0], 0.12 * body[1], 0.11 * body[2]), 12, 24));  // hen body
  const double hs = side(rng);
  const V3 hen_head(0.24, hs * 0.04, z0 + 0.2);
  p.append(taper({V3(0.14, 0, z0 + 0.12), V3(0.2, hs * 0.02, z0 + 0.17), hen_head}, 0.05, 0.04, 8, 14));
  p.append(ellipsoid(hen_head, V3(0.05, 0.04, 0.045), 10, 16));
  p.append(rod(hen_head + V3(0.03, 0, 0), hen_head + V3(0.09, 0, -0.01), 0.02, 0.002, 10, 4));  // beak
  p.append(placed(fin(V3(0.04, 0.01, 0.03), 4, 0.15), 1.0, M3::Identity(), hen_head + V3(0, 0, 0.05)));  // comb
  const int plumes = 3 + int(rng.below(3));
  for (int k = 0; k < plumes; ++k) {  // tail plumes fanning to one side
    const double a = -0.3 + 0.25 * k;
    p.append(taper({V3(-0.18, 0, z0 + 0.15), V3(-0.28, hs * a * 0.2, z0 + 0.25 + 0.04 * k),
                    V3(-0.3, hs * a * 0.35, z0 + 0.4 + 0.06 * k)}, 0.035, 0.008, 12, 10));
  }
  for (double s : {-1.0, 1.0})
    p.append(placed(fin(V3(0.13, 0.015, 0.06), 6, 0.06), 1.0, rot_z(s * 0.15) * rot_y(0.2), V3(-0.02, s * 0.12, z0 + 0.13)));
  // Rider: robe, torso, head, hat with side flaps.
  const double robe = 0.13 * U(rng, 0.85, 1.15);  // before the lean (draw_zyx)
  p.append(rod(V3(-0.02, 0, z0 + 0.2), V3(-0.02 + U(rng, -0.03, 0.03), 0, z0 + 0.48), robe, 0.07, 24, 8));
  const double turn = signed_U(rng, 0.25, 0.55);
  const double head_z = z0 + U(rng, 0.57, 0.63);  // before x (draw_zyx)
  const V3 head(U(rng, -0.02, 0.02), 0, head_z);
  p.append(ellipsoid(head, V3(0.065, 0.06, 0.075) * U(rng, 0.9, 1.1), 12, 24));
  p.append(ellipsoid(head + rot_z(turn) * V3(0.06, 0, -0.01), V3(0.02, 0.015, 0.02), 6, 10));  // nose
  p.append(placed(sq(V3(0.06, 0.07, 0.035), 0.3, 0.3, 8, 20), 1.0, rot_z(turn), head + V3(0, 0, 0.08)));
  for (double s : {-1.0, 1.0})
    p.append(rod(head + rot_z(turn) * V3(-0.02, s * 0.06, 0.08), head + rot_z(turn) * V3(-0.03, s * 0.15, 0.1), 0.012,
                 0.012, 8, 4));
  const double arm = side(rng);  // raised arm holding a tablet on this side
  p.append(taper({V3(0, arm * 0.09, z0 + 0.45), V3(0.08, arm * 0.12, z0 + 0.48), V3(0.12, arm * 0.08, z0 + 0.58)}, 0.03,
                 0.025, 10, 12));
  p.append(placed(sq(V3(0.012, 0.03, 0.09), 0.3, 0.3, 6, 16), 1.0, rot_y(-0.3), V3(0.13, arm * 0.08, z0 + 0.66)));
  p.append(taper({V3(0, -arm * 0.09, z0 + 0.45), V3(0.04, -arm * 0.13, z0 + 0.36), V3(0.06, -arm * 0.1, z0 + 0.28)},
                 0.03, 0.025, 10, 12));
  return p;
}

// Phoenix: bird with S-shaped neck, crest, folded wings and long tail plumes sweeping to one side.
Part phoenix(CounterRng& rng) {
  Part p;
  p.append(ridge_plinth(0.7, 0.17));
  const double z0 = 0.24;
  p.append(placed(ellipsoid(V3::Zero(), V3(0.2, 0.11, 0.13) * U(rng, 0.95, 1.05), 12, 24), 1.0, rot_y(-0.4),
                  V3(-0.02, 0, z0 + 0.2)));
  for (double s : {-1.0, 1.0}) {
    p.append(rod(V3(0.02, s * 0.05, z0 + 0.1), V3(0.03, s * 0.05, z0 + 0.01), 0.02, 0.015, 10, 4));
    p.append(placed(fin(V3(0.18, 0.02, 0.08), 9, 0.07), 1.0, rot_z(s * 0.1) * rot_y(-0.5 - 0.2 * s),
                    V3(-0.04, s * 0.12, z0 + 0.24)));
  }
  const double turn = signed_U(rng, 0.3, 0.6);
  const V3 head(0.1, 0.04 * turn, z0 + 0.62);
  p.append(taper({V3(0.08, 0, z0 + 0.3), V3(U(rng, 0.1, 0.18), 0, z0 + 0.42), V3(0.06, 0.02 * turn, z0 + 0.52), head}, 0.06, 0.035, 16, 16));
  p.append(ellipsoid(head, V3(0.06, 0.045, 0.05), 10, 20));
  p.append(rod(head + rot_z(turn) * V3(0.05, 0, 0), head + rot_z(turn) * V3(0.12, 0, -0.02), 0.022, 0.002, 10, 4));
  for (int k = 0; k < 3; ++k)  // crest
    p.append(taper({head + V3(-0.02, 0, 0.04), head + V3(-0.06 - 0.02 * k, 0.01 * k, 0.1 + 0.02 * k),
                    head + V3(-0.12 - 0.03 * k, 0.02 * k, 0.12 + 0.03 * k)}, 0.015, 0.004, 10, 8));
  const double ts = side(rng);
  const int plumes = 4 + int(rng.below(3));
  const double reach = U(rng, 0.8, 1.2);
  for (int k = 0; k < plumes; ++k) {
    const double a = reach * k / (plumes - 1.0);
    p.append(taper({V3(-0.18, 0, z0 + 0.15), V3(-0.3, ts * 0.05 * a, z0 + 0.25 + 0.05 * a),
                    V3(-0.32, ts * (0.05 + 0.12 * a), z0 + 0.5 + 0.1 * a), V3(-0.22, ts * (0.08 + 0.15 * a), z0 + 0.65 + 0.05 * a)},
                   0.03, 0.01, 16, 10));
    p.append(ellipsoid(V3(-0.22, ts * (0.08 + 0.15 * a), z0 + 0.65 + 0.05 * a), V3(0.035, 0.015, 0.025), 8, 12));  // eye of the plume
  }
  return p;
}

// Xing shi: standing winged, monkey-faced figure holding a vajra pestle across one side.
Part xing_shi(CounterRng& rng) {
  Part p;
  p.append(ridge_plinth(0.7, 0.17));
  const double z0 = 0.24;
  for (double s : {-1.0, 1.0}) {
    p.append(taper({V3(-0.02, s * 0.07, z0 + 0.34), V3(0.03, s * 0.08, z0 + 0.18), V3(0.01, s * 0.08, z0 + 0.03)}, 0.045,
                   0.035, 10, 14));
    p.append(ellipsoid(V3(0.04, s * 0.08, z0 + 0.025), V3(0.07, 0.04, 0.025), 8, 16));
  }
  p.append(tube(curve({V3(-0.02, 0, z0 + 0.3), V3(0.0, 0, z0 + 0.45), V3(0.01, 0, z0 + 0.58)}, 12),
                [](double s) { return V2(0.1 - 0.02 * s, 0.08 - 0.01 * s); }, ellipse_section(22), V3::UnitY()));
  HeadStyle h;
  h.snout_len = 0.45;
  h.snout_w = 0.9;
  h.ears = HeadStyle::round;
  h.jaw_open = 0.15;
  h.bumpy = true;
  const double yaw = signed_U(rng, 0.25, 0.5);
  p.append(placed(beast_head(h, rng), 0.16, rot_z(yaw), V3(0.03, 0, z0 + 0.7)));
  for (double s : {-1.0, 1.0}) {
    const double spread = s > 0 ? U(rng, 0.3, 0.45) : U(rng, 0.6, 0.85);
    p.append(placed(fin(V3(0.22 * U(rng, 0.8, 1.2), 0.02, 0.1), 8, 0.08), 1.0, rot_z(-s * spread) * rot_y(-0.9), V3(-0.12, s * 0.1, z0 + 0.55)));
  }
  const double hand = side(rng);
  const V3 grip(0.14, hand * 0.06, z0 + 0.45);
  p.append(taper({V3(0.0, hand * 0.1, z0 + 0.56), V3(0.08, hand * 0.14, z0 + 0.5), grip}, 0.03, 0.025, 10, 12));
  p.append(taper({V3(0.0, -hand * 0.1, z0 + 0.56), V3(0.03, -hand * 0.14, z0 + 0.45), V3(0.06, -hand * 0.1, z0 + 0.38)},
                 0.03, 0.025, 10, 12));
  const double pestle = U(rng, 0.8, 1.2);
  const V3 a = grip + V3(-0.02, 0, -0.16) * pestle, b = grip + V3(0.03, 0, 0.2) * pestle;  // vajra pestle, held upright
  p.append(rod(a, b, 0.015, 0.015, 12, 8));
  for (const V3& end : {a, b}) {
    Superquadric bulb;
    bulb.radii = V3(0.035, 0.035, 0.045);
    bulb.n_lat = 10;
    bulb.n_lon = 20;
    bulb.bump = [](double lat, double lon) { return 0.12 * std::cos(5 * lon) * std::cos(lat); };
    p.append(superquadric(bulb).translate(end));
  }
  return p;
}

Part zou_shou(Beast beast, CounterRng& rng) {
  QuadStyle q;
  HeadStyle& h = q.head;
  switch (beast) {
    case Beast::immortal: return immortal(rng);
    case Beast::phoenix: return phoenix(rng);
    case Beast::xing_shi: return xing_shi(rng);
    case Beast::dragon:
      h.snout_len = 1.3, h.horns = HeadStyle::antlers, h.whiskers = true, h.fangs = true, h.jaw_open = 0.35;
      q.scales = true, q.spikes = true, q.tail = QuadStyle::flame;
      break;
    case Beast::lion:
      h.snout_len = 0.8, h.mane = true, h.ears = HeadStyle::round, h.jaw_open = 0.25, h.fangs = true;
      q.tail = QuadStyle::bushy, q.ball = true, q.body_r = 0.11;
      break;
    case Beast::tian_ma:
      h.snout_len = 1.7, h.snout_w = 0.8, h.jaw_open = 0.1;
      q.horse_mane = true, q.wings = true, q.tail = QuadStyle::bushy, q.neck_len = 1.5, q.body_r = 0.09;
      break;
    case Beast::hai_ma:
      h.snout_len = 1.6, h.snout_w = 0.8, h.jaw_open = 0.12, h.bumpy = true;
      q.horse_mane = true, q.leg_flames = true, q.tail = QuadStyle::fish, q.neck_len = 1.4, q.body_r = 0.09;
      break;
    case Beast::suan_ni:
      h.snout_len = 0.8, h.ears = HeadStyle::round, h.flame_mane = true, h.jaw_open = 0.4, h.fangs = true;
      q.tail = QuadStyle::curl, q.body_r = 0.105;
      break;
    case Beast::xia_yu:
      h.snout_len = 1.2, h.ears = HeadStyle::fins, h.jaw_open = 0.45, h.fangs = true;
      q.scales = true, q.fins_for_legs = true, q.tail = QuadStyle::fish, q.body_r = 0.12, q.spikes = true;
      break;
    case Beast::xie_zhi:
      h.horns = HeadStyle::single, h.beard = true, h.jaw_open = 0.2;
      q.tail = QuadStyle::bushy, q.body_r = 0.1;
      break;
    case Beast::dou_niu:
      h.snout_len = 1.2, h.horns = HeadStyle::ox, h.whiskers = true, h.jaw_open = 0.3;
      q.scales = true, q.spikes = true, q.tail = QuadStyle::flame;
      break;
    case Beast::none: break;
  }
  h.skull *= U(rng, 0.92, 1.08);
  h.snout_len *= U(rng, 0.9, 1.1);
  h.horn_len *= U(rng, 0.85, 1.15);
  q.body_r *= U(rng, 0.9, 1.1);
  q.head_scale *= U(rng, 0.92, 1.08);
  q.lean = U(rng, -0.03, 0.04);
  return seated_quadruped(q, rng);
}

// Chui shou: a large beast bust on a ridge block, horns and flame mane streaming back.
Part chui_shou(int variant, CounterRng& rng) {
  Part p;
  p.append(sq(V3(0.5, 0.28, 0.1), 0.3, 0.3, 10, 36).translate(V3(0, 0, 0.1)));
  p.append(sq(V3(0.28, 0.24, 0.26) * U(rng, 0.95, 1.05), 0.6, 0.7, 14, 28).translate(V3(-0.05, 0, 0.42)));
  HeadStyle h;
  h.snout_len = U(rng, 0.9, 1.3);
  h.jaw_open = U(rng, 0.25, 0.5);
  h.fangs = true;
  h.bumpy = variant % 2 == 0;
  h.horns = std::array{HeadStyle::antlers, HeadStyle::ox, HeadStyle::single, HeadStyle::none}[variant % 4];
  h.mane = h.horns == HeadStyle::none;
  h.flame_mane = !h.mane;
  h.whiskers = variant % 3 != 1;
  h.beard = variant % 3 == 2;
  h.ears = (variant / 4) % 2 ? HeadStyle::round : HeadStyle::pointed;
  const double yaw = signed_U(rng, 0.2, 0.45);
  const double tilt = U(rng, 0.0, 0.2), head_size = U(rng, 0.42, 0.5);  // then the head (draw_zyx)
  p.append(placed(beast_head(h, rng), head_size, rot_z(yaw) * rot_y(-tilt), V3(0.15, 0, 0.78)));
  const double fs = side(rng);
  const Section star = star_section(20, 6, 0.3);
  const int flames = 3 + variant % 3;
  for (int k = 0; k < flames; ++k) {  // mane flames behind the neck, sweeping to one side
    const double a = double(k) / (flames - 1) - 0.5;
    const V3 b(-0.2, 0.2 * a, 0.55 + 0.15 * a);
    p.append(taper({b, b + V3(-0.2, fs * 0.08 + 0.15 * a, 0.12), b + V3(-0.38, fs * 0.16 + 0.2 * a, 0.3)}, 0.07, 0.01,
                   12, 20, &star));
  }
  return p;
}

// Tao shou: a square sleeve (over the corner-beam end) with a beast head at its front.
Part tao_shou(int variant, CounterRng& rng) {
  Part p;
  p.append(sq(V3(0.3, 0.3, 0.3), 0.25, 0.25, 24, 64).translate(V3(-0.3, 0, 0)));
  std::vector<V3> rim;
  for (int i = 0; i < 5; ++i) rim.push_back(V3(-0.04 + 0.02 * i, 0, 0));
  p.append(tube(rim, [](double) { return V2(0.33, 0.33); }, superellipse_section(40, 0.35), V3::UnitY()));
  HeadStyle h;
  h.snout_len = U(rng, 0.8, 1.3);
  h.jaw_open = U(rng, 0.2, 0.45);
  h.fangs = variant % 2 == 0;
  h.horns = std::array{HeadStyle::ox, HeadStyle::antlers, HeadStyle::none, HeadStyle::single}[variant % 4];
  h.mane = variant % 3 == 0;
  h.whiskers = variant % 3 == 1;
  h.bumpy = variant % 3 == 2;
  h.ears = HeadStyle::pointed;
  const double yaw = signed_U(rng, 0.12, 0.3);
  const double roll = signed_U(rng, 0.1, 0.25);
  p.append(placed(beast_head(h, rng), 0.55, rot_z(yaw) * rot_x(roll), V3(0.22, 0, 0.02)));
  return p;
}

// Wen shou (chiwen): head biting the ridge (towards -x), body rising, tail curling outwards at the
// top, fins down its outer edge, sword handle on one side and a small back beast on the other.
Part wen_shou(int variant, CounterRng& rng) {
  Part p;
  p.append(sq(V3(0.36, 0.24, 0.1), 0.3, 0.3, 10, 36).translate(V3(0, 0, 0.1)));
  HeadStyle h;
  h.snout_len = U(rng, 1.0, 1.35);
  h.jaw_open = U(rng, 0.45, 0.7);
  h.fangs = true;
  h.whiskers = variant % 2 == 0;
  h.horns = variant % 3 == 0 ? HeadStyle::antlers : HeadStyle::none;
  h.bumpy = variant % 3 == 1;
  h.ears = HeadStyle::pointed;
  const double look = signed_U(rng, 0.08, 0.2), head_size = U(rng, 0.36, 0.44);  // then the head (draw_zyx)
  p.append(placed(beast_head(h, rng), head_size, rot_z(kPi + look), V3(-0.08, 0, 0.45)));
  const double lean = U(rng, -0.05, 0.08);
  const V3 b0(0.1, 0, 0.5), b1(0.14 + lean, 0, 0.8), b2(0.05 + lean, 0, 1.1);
  const Section scales = star_section(32, 8 + variant % 4, 0.08);
  p.append(tube(curve({b0, b1, b2}, 16), [](double s) { return V2(0.2 - 0.06 * s, 0.17 - 0.05 * s); }, scales,
                V3::UnitY()));
  const double turns = U(rng, 0.9, 1.3);
  auto tail = spiral(b2 + V3(0.16, 0, 0.02), V3(-1, 0, 0), V3(0, 0, 1), 0.16, 0.05, turns, 30);
  tail.insert(tail.begin(), b2);
  p.append(taper(tail, 0.14, 0.04, 40, 24));
  const int fins = 5 + variant % 3;
  for (int k = 0; k < fins; ++k) {
    const V3 at = curve({b0, b1, b2}, fins + 2)[k + 1] + V3(0.16, 0, 0);
    p.append(rod(at, at + V3(0.1, 0, 0.06), 0.045, 0.004, 12, 4));
  }
  const double sword = side(rng);  // sword handle pinned into the top, on one side
  const V3 hilt = b2 + V3(-0.05, sword * 0.1, 0.02);
  p.append(rod(hilt, hilt + V3(-0.02, 0, 0.3), 0.035, 0.03, 14, 6));
  p.append(sq(V3(0.04, 0.1, 0.025), 0.3, 0.3, 8, 20).translate(hilt + V3(-0.01, 0, 0.12)));
  p.append(ellipsoid(hilt + V3(-0.02, 0, 0.32), V3(0.05, 0.05, 0.04), 10, 20));
  HeadStyle small;  // back beast (bei shou) on the other side
  small.snout_len = 0.9;
  small.ears = HeadStyle::round;
  small.jaw_open = 0.1;
  p.append(placed(beast_head(small, rng), 0.12, rot_z(-sword * 1.2), V3(0.2, -sword * 0.14, 0.75)));
  const double cs = side(rng);  // one claw raised beside the head
  p.append(taper({V3(0.05, cs * 0.18, 0.35), V3(0.0, cs * 0.28, 0.45), V3(-0.06, cs * 0.26, 0.6)}, 0.05, 0.035, 10, 14));
  for (int k = 0; k < 3; ++k)
    p.append(rod(V3(-0.06, cs * 0.26, 0.6), V3(-0.12, cs * (0.22 + 0.04 * k), 0.66), 0.015, 0.003, 8, 4));
  return p;
}

// A relief motif on a disc face in the (y, z) plane at x = x0 (round tile ends, drip lips).
void relief(Part& p, int motif, double x0, double radius, CounterRng& rng) {
  const double r = radius;
  switch (motif % 7) {
    case 0: {  // coiled dragon: a chiral spiral
      auto s = spiral(V3(x0, 0, 0), V3(0, 1, 0), V3(0, 0, 1), 0.7 * r, 0.1 * r, U(rng, 1.6, 2.2), 48);
      p.append(taper(s, 0.09 * r, 0.04 * r, 60, 10));
      break;
    }
    case 1:  // the character shou: bars of unequal length
      for (int k = 0; k < 4; ++k) {
        const double w = r * (0.25 + 0.12 * ((k * 3) % 4));
        p.append(sq(V3(0.05 * r, w, 0.06 * r), 0.3, 0.3, 6, 16).translate(V3(x0, 0.08 * r * (k - 1.5), r * (0.45 - 0.3 * k))));
      }
      p.append(sq(V3(0.05 * r, 0.06 * r, 0.55 * r), 0.3, 0.3, 6, 16).translate(V3(x0, 0.2 * r, 0)));
      break;
    case 2:  // lotus: petals with a spiral seed pod
      for (int k = 0; k < 8; ++k) {
        const double a = 2 * kPi * k / 8 + 0.2;
        p.append(placed(ellipsoid(V3::Zero(), V3(0.05 * r, 0.28 * r, 0.1 * r), 8, 16), 1.0, rot_x(a),
                        V3(x0, 0.45 * r * std::cos(a), 0.45 * r * std::sin(a))));
      }
      p.append(taper(spiral(V3(x0, 0, 0), V3(0, 1, 0), V3(0, 0, 1), 0.2 * r, 0.03 * r, 1.2, 20), 0.06 * r, 0.03 * r, 24, 8));
      break;
    case 3: {  // a beast face looking to one side
      HeadStyle h;
      h.snout_len = 0.7;
      h.ears = HeadStyle::round;
      h.jaw_open = 0.2;
      const double look = side(rng);  // then the head (draw_zyx)
      p.append(placed(beast_head(h, rng), 0.6 * r, rot_z(look * 0.45), V3(x0, 0, 0)));
      break;
    }
    case 4:  // S scroll (two opposite spirals)
      for (double s : {-1.0, 1.0})
        p.append(taper(spiral(V3(x0, s * 0.3 * r, s * 0.2 * r), V3(0, s, 0), V3(0, 0, s), 0.35 * r, 0.05 * r, 1.4, 30),
                       0.08 * r, 0.04 * r, 36, 10));
      break;
    case 5:  // rings and three dots off centre
      p.append(taper(spiral(V3(x0, 0, 0), V3(0, 1, 0), V3(0, 0, 1), 0.5 * r, 0.5 * r, 0.85, 30), 0.06 * r, 0.06 * r, 36, 10));
      for (int k = 0; k < 3; ++k)
        p.append(ellipsoid(V3(x0, r * (0.25 - 0.2 * k), r * (0.1 * k - 0.2)), V3(0.06, 0.1, 0.1) * r, 8, 16));
      break;
    case 6: {  // phoenix in flight: body, wing and tail curves
      p.append(ellipsoid(V3(x0, -0.1 * r, 0.1 * r), V3(0.06 * r, 0.25 * r, 0.12 * r), 10, 20));
      p.append(taper({V3(x0, 0.1 * r, 0.15 * r), V3(x0, 0.35 * r, 0.45 * r), V3(x0, 0.1 * r, 0.6 * r)}, 0.07 * r, 0.02 * r, 16, 10));
      p.append(taper({V3(x0, -0.3 * r, 0.05 * r), V3(x0, -0.5 * r, -0.3 * r), V3(x0, -0.2 * r, -0.55 * r)}, 0.06 * r, 0.015 * r, 16, 10));
      break;
    }
  }
}

// Gou tou: a barrel (cover) tile along x ending in a round face with a bead ring and a motif.
Part gou_tou(int variant, CounterRng& rng) {
  Part p;
  const double r = U(rng, 0.055, 0.07);
  std::vector<V3> path;
  for (int i = 0; i < 12; ++i) path.push_back(V3(-0.2 + 0.2 * i / 11.0, 0, 0.35 * r));
  p.append(tube(path, [=](double) { return V2(r, r); }, d_section(64), V3::UnitY()));
  p.append(rod(V3(-0.001, 0, 0.3 * r), V3(0.015, 0, 0.3 * r), 1.1 * r, 1.1 * r, 64, 4));
  const int beads = 14 + variant % 4;
  for (int k = 0; k < beads; ++k) {
    const double a = 2 * kPi * k / beads;
    p.append(ellipsoid(V3(0.016, 0.9 * r * std::cos(a), 0.3 * r + 0.9 * r * std::sin(a)), V3(0.006, 0.008, 0.008) * r / 0.06,
                       8, 14));
  }
  Part motif;
  relief(motif, variant, 0.018, 0.8 * r, rng);
  p.append(motif.translate(V3(0, 0, 0.3 * r)));
  // Nail cap (ding mao) on the crown of the tile, set off the centre line on one side.
  const double cap = side(rng);
  p.append(ellipsoid(V3(-0.07, cap * 0.45 * r, 1.0 * r), V3(0.35 * r, 0.3 * r, 0.25 * r), 12, 24));
  return p;
}

// Di shui: a concave pan tile along x with a hanging, pointed drip lip carrying a motif.
Part di_shui(int variant, CounterRng& rng) {
  Part p;
  const double w = U(rng, 0.1, 0.13);
  Part tile = sq(V3(0.12, w, 0.01), 0.25, 0.3, 20, 80);
  tile.deform([=](const V3& q) { return V3(q.x(), q.y(), q.z() + 1.2 * q.y() * q.y()); });  // concave across
  p.append(tile.translate(V3(-0.12, 0, 0.06)));
  Part lip = sq(V3(0.01, w, 0.06), 0.3, 0.3, 24, 72);
  const double point = 0.25 + 0.1 * (variant % 3);  // lip narrows downwards to a point
  lip.deform([=](const V3& q) {
    const double t = (q.z() + 0.06) / 0.12;
    return V3(q.x(), q.y() * (point + (1 - point) * t), q.z());
  });
  p.append(lip.translate(V3(0.005, 0, 0.02)));
  Part motif;
  relief(motif, variant + 3, 0.016, 0.05, rng);
  p.append(motif.translate(V3(0, 0, 0.035)));
  // Overlap lug on one edge, where the neighbouring tile laps over.
  const double lug = side(rng);
  p.append(sq(V3(0.05, 0.02, 0.015), 0.4, 0.4, 10, 24).translate(V3(-0.14, lug * (w - 0.01), 0.06 + 1.2 * w * w + 0.01)));
  return p;
}

// Bao ding: a finial of stacked round parts on a square base, with a helical ribbon (chiral) and
// a mounting tenon on one side.
Part bao_ding(int variant, CounterRng& rng) {
  Part p;
  p.append(sq(V3(0.32, 0.32, 0.08), 0.25, 0.25, 10, 40).translate(V3(0, 0, 0.08)));
  p.append(sq(V3(0.06, 0.09, 0.05), 0.3, 0.3, 6, 16).translate(V3(0.34, 0, 0.06)));  // tenon
  p.append(rod(V3(0, 0, 0.15), V3(0, 0, 0.35), 0.22, 0.16, 40, 6));
  double z = 0.35;
  for (int k = 0; k < 10; ++k) {  // lotus petal ring
    const double a = 2 * kPi * k / 10;
    p.append(placed(ellipsoid(V3::Zero(), V3(0.04, 0.08, 0.1), 8, 14), 1.0, rot_z(a) * rot_y(0.3),
                    V3(0.2 * std::cos(a), 0.2 * std::sin(a), z + 0.06)));
  }
  switch (variant % 6) {
    case 0:  // gourd
      p.append(ellipsoid(V3(0, 0, z + 0.25), V3(0.22, 0.22, 0.22), 16, 40));
      p.append(ellipsoid(V3(0, 0, z + 0.58), V3(0.14, 0.14, 0.15), 14, 32));
      z += 0.72;
      break;
    case 1:  // pearl on a waist
      p.append(rod(V3(0, 0, z), V3(0, 0, z + 0.2), 0.12, 0.08, 32, 5));
      p.append(ellipsoid(V3(0, 0, z + 0.4), V3(0.2, 0.2, 0.2), 16, 40));
      z += 0.6;
      break;
    case 2:  // tiered pagoda
      for (int t = 0; t < 4; ++t) {
        const double rr = 0.22 - 0.04 * t;
        p.append(sq(V3(rr, rr, 0.04), 0.5, 0.4, 8, 40).translate(V3(0, 0, z + 0.06 + 0.13 * t)));
        p.append(rod(V3(0, 0, z + 0.1 + 0.13 * t), V3(0, 0, z + 0.19 + 0.13 * t), 0.08, 0.07, 24, 3));
      }
      z += 0.6;
      break;
    case 3:  // lotus bud
      p.append(sq(V3(0.18, 0.18, 0.3), 1.4, 1.0, 16, 40).translate(V3(0, 0, z + 0.3)));
      z += 0.6;
      break;
    case 4:  // vase
      p.append(tube(curve({V3(0, 0, z), V3(0, 0, z + 0.15), V3(0, 0, z + 0.35), V3(0, 0, z + 0.5)}, 16),
                    [](double s) { const double r = 0.08 + 0.14 * std::sin(kPi * (0.2 + 0.6 * s)) * (1 - 0.5 * s); return V2(r, r); },
                    ellipse_section(40)));
      z += 0.5;
      break;
    case 5:  // octagonal drum with a pearl
      p.append(tube(curve({V3(0, 0, z), V3(0, 0, z + 0.3)}, 4), [](double) { return V2(0.2, 0.2); },
                    star_section(48, 8, 0.08)));
      p.append(ellipsoid(V3(0, 0, z + 0.42), V3(0.13, 0.13, 0.13), 14, 32));
      z += 0.55;
      break;
  }
  // Flame jewel on top, leaning to one side.
  const double lean = signed_U(rng, 0.04, 0.09);
  p.append(taper({V3(0, 0, z), V3(lean * 0.5, 0.3 * lean, z + 0.12), V3(lean, 0.5 * lean, z + 0.26)}, 0.07, 0.005, 14, 20));
  // Helical ribbon around the stem (a right-handed helix has no mirror image of itself).
  std::vector<V3> helix;
  const double turns = U(rng, 1.2, 1.8);
  for (int i = 0; i < 48; ++i) {
    const double t = i / 47.0, a = 2 * kPi * turns * t;
    helix.push_back(V3(0.25 * std::cos(a), 0.25 * std::sin(a), 0.18 + 0.35 * t));
  }
  p.append(taper(helix, 0.025, 0.02, 64, 10));
  return p;
}

// Jian ba: the sword handle pinned into a wen shou: ridged grip, guard, pommel, tassel on one side.
Part jian_ba(int variant, CounterRng& rng) {
  Part p;
  p.append(sq(V3(0.12, 0.06, 0.04), 0.3, 0.3, 16, 48).translate(V3(0, 0, 0.04)));
  p.append(sq(V3(0.05, 0.025, 0.12), 0.4, 0.4, 16, 48).translate(V3(0, 0, 0.18)));  // blade root
  p.append(sq(V3(0.04, 0.16 + 0.03 * variant, 0.03), 0.3, 0.6, 12, 48).translate(V3(0, 0, 0.32)));  // guard
  p.append(tube(curve({V3(0, 0, 0.34), V3(0, 0, 0.6)}, 24), [](double) { return V2(0.035, 0.035); },
                star_section(48, 10, 0.15)));
  p.append(ellipsoid(V3(0, 0, 0.64), V3(0.06, 0.06, 0.05), 16, 32));
  const double s = side(rng);
  p.append(taper({V3(0, s * 0.04, 0.62), V3(0.02, s * 0.1, 0.55), V3(0.03, s * 0.12, 0.4)}, 0.012, 0.012, 12, 8));
  p.append(rod(V3(0.03, s * 0.12, 0.42), V3(0.03, s * 0.125, 0.3), 0.015, 0.03, 16, 5));  // tassel
  return p;
}

// Bei shou: the small back beast of a wen shou, a head on a shaped block, turned aside.
Part bei_shou(int variant, CounterRng& rng) {
  Part p;
  p.append(sq(V3(0.2, 0.14, 0.08), 0.4, 0.4, 24, 64).translate(V3(-0.05, 0, 0.08)));
  HeadStyle h;
  h.snout_len = U(rng, 0.8, 1.1);
  h.ears = variant % 2 ? HeadStyle::round : HeadStyle::pointed;
  h.horns = variant % 2 ? HeadStyle::none : HeadStyle::single;
  h.mane = variant % 2 == 1;
  h.jaw_open = 0.15;
  const double look = signed_U(rng, 0.6, 1.0);  // then the head (draw_zyx)
  p.append(placed(beast_head(h, rng), 0.3, rot_z(look), V3(0.05, 0, 0.28)));
  return p;
}

// Ji hua: a ridge tile with a flower-and-scroll relief on one face only.
Part ji_hua(int variant, CounterRng& rng) {
  Part p;
  p.append(sq(V3(0.25, 0.08, 0.14), 0.25, 0.25, 28, 96).translate(V3(0, 0, 0.14)));
  Part face;
  relief(face, variant == 0 ? 2 : 4, 0.0, 0.1, rng);
  face.transform(rot_z(kPi / 2), V3(U(rng, -0.06, 0.06), 0.085, 0.15));
  p.append(face);
  p.append(taper(spiral(V3(0.15, 0.085, 0.12), V3(1, 0, 0), V3(0, 0, 1), 0.06, 0.01, 1.5, 24), 0.012, 0.006, 30, 8));
  return p;
}

// Wang shou: a seated gazing beast on the gable end, head turned far out to one side.
Part wang_shou(CounterRng& rng) {
  QuadStyle q;
  q.head.snout_len = 1.1;
  q.head.jaw_open = 0.5;
  q.head.fangs = true;
  q.head.ears = HeadStyle::pointed;
  q.head.horns = HeadStyle::ox;
  q.head.horn_len = 0.6;
  q.spikes = true;
  q.tail = QuadStyle::curl;
  q.head_scale = 0.28;
  Part p = seated_quadruped(q, rng);
  p.append(placed(beast_head(q.head, rng), 0.12, rot_z(1.4), V3(-0.25, 0.2, 0.25)));  // a cub at its side
  return p;
}

}  // namespace

Part build_shape(Shape shape, Beast beast, int variant, CounterRng& rng) {
  switch (shape) {
    case Shape::zou_shou: return zou_shou(beast, rng);
    case Shape::chui_shou: return chui_shou(variant, rng);
    case Shape::tao_shou: return tao_shou(variant, rng);
    case Shape::wen_shou: return wen_shou(variant, rng);
    case Shape::gou_tou: return gou_tou(variant, rng);
    case Shape::di_shui: return di_shui(variant, rng);
    case Shape::bao_ding: return bao_ding(variant, rng);
    case Shape::jian_ba: return jian_ba(variant, rng);
    case Shape::bei_shou: return bei_shou(variant, rng);
    case Shape::ji_hua: return ji_hua(variant, rng);
    case Shape::wang_shou: return wang_shou(rng);
  }
  return {};
}

}  // namespace jishou::starter
