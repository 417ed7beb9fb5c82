// Synthetic buildings: roof geometry (slopes, ridges, eaves, corner beams), component placement
// by the library's rules, the Embree survey and the detector simulation.
#include "synth/synth.hpp"
#include "library/json_io.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <nlohmann/json.hpp>

#include "engine/cloud_io.hpp"
#include "engine/embree_scene.hpp"
#include "library/atomic_file.hpp"
#include "library/codes.hpp"
#include "library/error.hpp"
#include "library/random.hpp"
#include "synth/scene_mesh.hpp"
#include "synth/survey.hpp"
#include "synth/synth_photos.hpp"

namespace jishou {
namespace fs = std::filesystem;
using Eigen::Vector2d;
using Eigen::Vector3d;

using namespace synth_detail;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kSizeGradeLo = 0.85, kSizeGradeHi = 1.25;  // the drawn size grade's range
constexpr double kComplexPitch = 80;  // building centres of a complex on this grid (m)
constexpr double kGroundReach = 20;   // the ground plane reaches this far past the building (m)
constexpr double kMinSpacing = 0.01, kMaxSpacing = 0.1;     // the uav survey's spacing range (m)

SurveySettings survey_settings(const SynthSettings& st) {
  SurveySettings s;
  s.seed = st.seed;
  if (st.survey == "close") s.kind = SurveyKind::close;
  else if (st.survey != "uav") throw UsageError(fmt::format("synth: unknown survey '{}' (uav or close)", st.survey));
  if (!(st.survey_spacing >= kMinSpacing && st.survey_spacing <= kMaxSpacing))
    throw UsageError(fmt::format("synth: survey spacing {} m is outside {}..{} m", st.survey_spacing, kMinSpacing, kMaxSpacing));
  s.spacing = st.survey_spacing;
  if (!std::isnan(st.site_yaw_deg) && !std::isfinite(st.site_yaw_deg))
    throw UsageError("synth: the site heading must be a finite number of degrees");
  if (!(st.size_grade == 0 || (st.size_grade >= 0.5 && st.size_grade <= 2.0)))
    throw UsageError(fmt::format("synth: size grade {} is outside 0.5..2", st.size_grade));
  return s;
}

// ---- roof geometry --------------------------------------------------------------------------------

struct Ridge {
  Vector3d a, b;         // centreline at the slope junction; for beast ridges a = outer (lower) end
  double width = 0.3, height = 0.35;
  Vector3d up() const {  // cross-section up: vertical, made perpendicular to the ridge
    const Vector3d d = (b - a).normalized();
    Vector3d z = Vector3d::UnitZ() - d.z() * d;
    return z.norm() < 1e-9 ? Vector3d::UnitX() : z.normalized();
  }
  Vector3d top(double s) const { return a + (b - a).normalized() * s + up() * height; }  // s: metres from a
  double length() const { return (b - a).norm(); }
};

struct Eave {
  Vector3d a, b, outward;  // edge at eave height, horizontal outward normal
};
struct Corner {
  Vector3d p, outward;  // eave corner, horizontal outward diagonal
};

// One eave's roof between its eave height and its top: the concave 举架 profile (the slope sags
// by sag·t(1−t) of its rise at the height fraction t) and the upturned corners 起翘 (lifted by
// `upturn` at the eave corners, fading over `reach` in plan and up the slope).
struct Band {
  double z_eave = 0, z_top = 0;  // m
  double sag = 0;                // fraction of the rise
  Vector2d half = Vector2d::Zero();  // eave rectangle half sizes (m)
  double upturn = 0, reach = 1;  // m
};

struct Roof {
  std::vector<std::vector<Vector3d>> slopes;
  std::vector<Ridge> ridges;
  std::vector<int> beast_ridges;   // ridges that carry immortal + zou shou + chui shou (a = outer end)
  std::vector<int> gable_ridges;   // gable-and-hip: chui shou only, near their lower end a
  int main_ridge = -1;             // wen shou at both ends
  double wen_shou_length = 0;      // the main ridge's solid stops this far from its ends (set with the wen shou)
  std::vector<Eave> eaves;
  std::vector<Corner> corners;     // tao shou on the corner beams
  std::optional<Vector3d> apex;    // pyramids: bao ding
  std::vector<std::pair<Vector3d, Vector3d>> walls;  // boxes (lo, hi)
  std::vector<Band> bands;         // lower eave first on double-eave roofs
  double band_split = 0;           // heights below belong to bands[0] when there are two
  Vector3d extent = Vector3d::Zero();  // footprint half-sizes and top height

  // The roof's deformation of a point of the straight-sloped geometry (built first, then bent).
  Vector3d deform(const Vector3d& p) const {
    if (bands.empty()) return p;
    const Band& b = (bands.size() > 1 && p.z() < band_split) ? bands.front() : bands.back();
    const double rise = b.z_top - b.z_eave, t = std::clamp((p.z() - b.z_eave) / rise, 0.0, 1.0);
    double dz = -b.sag * rise * t * (1 - t);
    if (b.upturn > 0) {
      const double rho = (p.head<2>().cwiseAbs() - b.half).norm();
      const double w = std::max(0.0, 1 - rho / b.reach);
      dz += b.upturn * w * w * (1 - t) * (1 - t);
    }
    return p + Vector3d(0, 0, dz);
  }
};

struct Dims {
  double L, D, He;   // eave rectangle (full length, depth) and eave height
  double pitch;      // slope angle (rad)
};

void add_eaves_of(Roof& r, const Dims& d, bool long_sides_only, int per_side) {
  const double x = d.L / 2, y = d.D / 2, z = d.He;
  std::vector<Eave> sides = {{{-x, -y, z}, {x, -y, z}, -Vector3d::UnitY()}, {{x, y, z}, {-x, y, z}, Vector3d::UnitY()}};
  if (!long_sides_only) {
    sides.push_back({{x, -y, z}, {x, y, z}, Vector3d::UnitX()});
    sides.push_back({{-x, y, z}, {-x, -y, z}, -Vector3d::UnitX()});
  }
  for (const Eave& e : sides)
    for (int k = 0; k < per_side; ++k) {
      const double t0 = double(k) / per_side, t1 = double(k + 1) / per_side;
      r.eaves.push_back({e.a + t0 * (e.b - e.a), e.a + t1 * (e.b - e.a), e.outward});
    }
}

void add_corners_of(Roof& r, const Dims& d) {
  for (int sx : {-1, 1})
    for (int sy : {-1, 1})
      r.corners.push_back({{sx * d.L / 2, sy * d.D / 2, d.He}, Vector3d(sx, sy, 0).normalized()});
}

// Hip roof on the eave rectangle: main ridge, four hip ridges (outer end at the corners).
void hip_roof(Roof& r, const Dims& d) {
  const double x = d.L / 2, y = d.D / 2, Hr = d.He + y * std::tan(d.pitch), a = x - y;
  r.slopes.push_back({{-x, -y, d.He}, {x, -y, d.He}, {a, 0, Hr}, {-a, 0, Hr}});
  r.slopes.push_back({{x, y, d.He}, {-x, y, d.He}, {-a, 0, Hr}, {a, 0, Hr}});
  r.slopes.push_back({{x, -y, d.He}, {x, y, d.He}, {a, 0, Hr}});
  r.slopes.push_back({{-x, y, d.He}, {-x, -y, d.He}, {-a, 0, Hr}});
  r.main_ridge = int(r.ridges.size());
  r.ridges.push_back({{-a, 0, Hr}, {a, 0, Hr}, 0.4, 0.5});
  for (int sx : {-1, 1})
    for (int sy : {-1, 1}) {
      r.beast_ridges.push_back(int(r.ridges.size()));
      r.ridges.push_back({{sx * x, sy * y, d.He}, {sx * a, 0, Hr}});
    }
  r.extent = Vector3d(x, y, Hr);
}

// Gable-and-hip: a gable roof on top of a hip skirt; gable ridges down the gable triangles and
// corner ridges from their feet to the eave corners (the beast ridges).
void gable_hip_roof(Roof& r, const Dims& d) {
  const double x = d.L / 2, y = d.D / 2, t = std::tan(d.pitch), Hr = d.He + y * t;
  const double yg = 0.55 * y, a = x - (y - yg), Hg = Hr - yg * t;
  // A front slope is not convex in plan (its outline turns back at the gable feet): each is laid
  // as two convex pieces, a trapezoid up to the gable feet and the strip between the gables, so
  // no triangle of it spans the end skirt.
  r.slopes.push_back({{-x, -y, d.He}, {x, -y, d.He}, {a, -yg, Hg}, {-a, -yg, Hg}});
  r.slopes.push_back({{x, y, d.He}, {-x, y, d.He}, {-a, yg, Hg}, {a, yg, Hg}});
  r.slopes.push_back({{x, -y, d.He}, {x, y, d.He}, {a, yg, Hg}, {a, -yg, Hg}});
  r.slopes.push_back({{-x, y, d.He}, {-x, -y, d.He}, {-a, -yg, Hg}, {-a, yg, Hg}});
  r.slopes.push_back({{a, -yg, Hg}, {a, yg, Hg}, {a, 0, Hr}});    // gable triangles (flat)
  r.slopes.push_back({{-a, yg, Hg}, {-a, -yg, Hg}, {-a, 0, Hr}});
  r.slopes.push_back({{-a, -yg, Hg}, {a, -yg, Hg}, {a, 0, Hr}, {-a, 0, Hr}});
  r.slopes.push_back({{a, yg, Hg}, {-a, yg, Hg}, {-a, 0, Hr}, {a, 0, Hr}});
  r.main_ridge = int(r.ridges.size());
  r.ridges.push_back({{-a, 0, Hr}, {a, 0, Hr}, 0.4, 0.5});
  for (int sx : {-1, 1})
    for (int sy : {-1, 1}) {
      r.gable_ridges.push_back(int(r.ridges.size()));
      r.ridges.push_back({{sx * a, sy * yg, Hg}, {sx * a, 0, Hr}});
      r.beast_ridges.push_back(int(r.ridges.size()));
      r.ridges.push_back({{sx * x, sy * y, d.He}, {sx * a, sy * yg, Hg}});
    }
  r.extent = Vector3d(x, y, Hr);
}

void pyramid_roof(Roof& r, const Dims& d) {
  const double x = d.L / 2, y = d.D / 2, Ha = d.He + y * std::tan(d.pitch);
  const Vector3d apex(0, 0, Ha);
  r.slopes.push_back({{-x, -y, d.He}, {x, -y, d.He}, apex});
  r.slopes.push_back({{x, -y, d.He}, {x, y, d.He}, apex});
  r.slopes.push_back({{x, y, d.He}, {-x, y, d.He}, apex});
  r.slopes.push_back({{-x, y, d.He}, {-x, -y, d.He}, apex});
  for (int sx : {-1, 1})
    for (int sy : {-1, 1}) {
      r.beast_ridges.push_back(int(r.ridges.size()));
      r.ridges.push_back({{sx * x, sy * y, d.He}, apex});
    }
  r.apex = apex + Vector3d(0, 0, 0.25);
  r.extent = Vector3d(x, y, Ha);
}

// The round ridge of an SG roof (卷棚): the slopes stop this far either side of the crest line
// and roll over it on an arc tangent to both, in kRollPieces flat strips; no main ridge (m).
constexpr double kRollHalfWidthM = 0.35;
constexpr int kRollPieces = 6;

// Gable roofs (SO overhanging, SF flush, SG flush with a round ridge): two slopes, gable ridges
// on the four gable edges (outer end at the eave); a main ridge on the sharp crest, or the roll
// with the gable ridges' pairs joined over it.
void gable_roof(Roof& r, const Dims& d, double overhang, bool round) {
  const double x = d.L / 2 + overhang, y = d.D / 2, t = std::tan(d.pitch), Hr = d.He + y * t;
  const double c = round ? kRollHalfWidthM : 0.0, zt = Hr - c * t;  // where the slopes stop
  r.slopes.push_back({{-x, -y, d.He}, {x, -y, d.He}, {x, -c, zt}, {-x, -c, zt}});
  r.slopes.push_back({{x, y, d.He}, {-x, y, d.He}, {-x, c, zt}, {x, c, zt}});
  double top = Hr;
  if (round) {
    const double R = c / std::sin(d.pitch), z0 = zt - R * std::cos(d.pitch);  // the arc's radius and centre
    auto arc = [&](int k) {
      const double a = d.pitch * (2.0 * k / kRollPieces - 1);
      return Vector2d(R * std::sin(a), z0 + R * std::cos(a));
    };
    for (int k = 0; k < kRollPieces; ++k) {
      const Vector2d p = arc(k), q = arc(k + 1);
      r.slopes.push_back({{-x, p.x(), p.y()}, {x, p.x(), p.y()}, {x, q.x(), q.y()}, {-x, q.x(), q.y()}});
    }
    top = z0 + R;
  }
  const double xw = d.L / 2;
  r.slopes.push_back({{xw, -y + 0.6, d.He}, {xw, y - 0.6, d.He}, {xw, 0, top - 0.3}});  // gable walls
  r.slopes.push_back({{-xw, y - 0.6, d.He}, {-xw, -y + 0.6, d.He}, {-xw, 0, top - 0.3}});
  if (!round) {
    r.main_ridge = int(r.ridges.size());
    r.ridges.push_back({{-x + 0.2, 0, Hr}, {x - 0.2, 0, Hr}, 0.4, 0.5});
  }
  for (int sx : {-1, 1}) {
    for (int sy : {-1, 1}) {
      r.beast_ridges.push_back(int(r.ridges.size()));
      r.ridges.push_back({{sx * (x - 0.2), sy * y, d.He}, {sx * (x - 0.2), round ? sy * c : 0.0, zt}});
    }
    if (round) r.ridges.push_back({{sx * (x - 0.2), -c, zt}, {sx * (x - 0.2), c, zt}});  // over the roll
  }
  r.extent = Vector3d(x, y, top);
}

// The lower skirt of a double-eave roof: from the lower eave rectangle up to the upper walls; its
// corner ridges carry beast rows too.
void lower_skirt(Roof& r, const Dims& lower, double inset) {
  const double x = lower.L / 2, y = lower.D / 2, z = lower.He;
  const double xi = x - inset, yi = y - inset, zi = z + inset * std::tan(lower.pitch);
  r.slopes.push_back({{-x, -y, z}, {x, -y, z}, {xi, -yi, zi}, {-xi, -yi, zi}});
  r.slopes.push_back({{x, y, z}, {-x, y, z}, {-xi, yi, zi}, {xi, yi, zi}});
  r.slopes.push_back({{x, -y, z}, {x, y, z}, {xi, yi, zi}, {xi, -yi, zi}});
  r.slopes.push_back({{-x, y, z}, {-x, -y, z}, {-xi, -yi, zi}, {-xi, yi, zi}});
  for (int sx : {-1, 1})
    for (int sy : {-1, 1}) {
      r.beast_ridges.push_back(int(r.ridges.size()));
      r.ridges.push_back({{sx * x, sy * y, z}, {sx * xi, sy * yi, zi}, 0.3, 0.35});
    }
}

// The deformation of one eave's roof: sag from the 举架 sequence, corner lift on roofs with corners.
Band band_of(const Dims& d, double z_top, bool corners, CounterRng& rng) {
  Band b;
  b.z_eave = d.He;
  b.z_top = z_top;
  b.sag = 0.22 + 0.16 * rng.uniform();
  b.half = Vector2d(d.L / 2, d.D / 2);
  b.upturn = corners ? 0.15 + 0.25 * rng.uniform() : 0.0;
  b.reach = 0.45 * std::min(d.L, d.D) / 2;
  return b;
}

// The roof of a type at size grade S (component scale): long enough for the beast rows.
Roof build_roof(const std::string& type, int grade, double S, CounterRng& rng) {
  Roof r;
  const bool dbl = type[0] == 'D';
  const char form = type[1];  // H hip, G gable-and-hip (DG), A gable-and-hip (SA), P pyramid, O G F gables
  const bool hip_form = form == 'H', gh_form = (type == "DG" || type == "SA"), pyr = form == 'P';
  // Beast-ridge length needed by the row (slot pitch ~0.42 m at grade 1, plus the chui shou),
  // and the half depth that gives it for this roof form.
  const double row = S * (0.42 * (grade + 1) + 2.0);
  const double half = gh_form ? row / 0.62 : (hip_form || pyr) ? row / 1.3 : row * 0.95;
  double D = std::max(8.0, 2 * half) + 1.5 * rng.uniform();
  double L = pyr ? D : D * (1.6 + 0.3 * rng.uniform());
  const double pitch = (28 + 6 * rng.uniform()) * kPi / 180;
  const double ov = 1.2;  // eave overhang over the walls
  double He = 4.5 + rng.uniform();
  const bool gable = !hip_form && !gh_form && !pyr;
  double wx = L / 2 - ov, wy = D / 2 - ov;
  if (dbl) {
    const double lower_pitch = pitch * 0.8;
    const double inset = std::max(2.4, row / std::sqrt(2 + std::pow(std::tan(lower_pitch), 2)) + 0.3);
    const Dims lower{L + 2 * (inset - ov), D + 2 * (inset - ov), He, lower_pitch};
    lower_skirt(r, lower, inset);
    add_eaves_of(r, lower, false, 1);
    add_corners_of(r, lower);
    const double zi = He + inset * std::tan(lower.pitch);
    const double He2 = zi + 2.2;
    r.walls.push_back({Vector3d(-wx, -wy, zi - 0.5), Vector3d(wx, wy, He2)});
    r.bands.push_back(band_of(lower, zi, true, rng));
    r.band_split = 0.5 * (zi + He2);
    wx = lower.L / 2 - ov, wy = lower.D / 2 - ov;
    He = He2;
  }
  const Dims up{L, D, He, pitch};
  if (hip_form) hip_roof(r, up);
  else if (gh_form) gable_hip_roof(r, up);
  else if (pyr) pyramid_roof(r, up);
  else gable_roof(r, up, form == 'O' ? 0.5 : 0.0, form == 'G');
  r.bands.push_back(band_of(up, r.extent.z(), !gable, rng));
  add_eaves_of(r, up, gable, gable ? 2 : 1);
  if (!gable) add_corners_of(r, up);
  r.walls.push_back({Vector3d(-wx, -wy, 0), Vector3d(wx, wy, dbl ? r.corners.front().p.z() + 0.3 : He)});
  if (dbl) r.extent.head<2>() = Vector2d(wx + ov, wy + ov);
  return r;
}

// ---- templates ----------------------------------------------------------------------------------

int roof_index(const std::string& rt) {
  const auto t = roof_type_table();
  for (std::size_t i = 0; i < t.size(); ++i)
    if (rt == t[i].code) return int(i);
  return 0;
}

// Library entries of a kind, preferring the building's roof type, else the nearest roof type in
// rank order; one of them chosen by `pick`.
const Entry& choose(const Library& lib, Category c, Beast b, const char* pinyin, const std::string& roof,
                    std::uint64_t pick) {
  std::map<int, std::vector<const Entry*>> by_distance;
  for (const Entry& e : lib.entries) {
    if (e.category != c || e.beast != b) continue;
    if (pinyin && e.names.pinyin != pinyin) continue;
    by_distance[std::abs(roof_index(e.code.substr(0, 2)) - roof_index(roof))].push_back(&e);
  }
  if (by_distance.empty())
    throw UsageError(fmt::format("the library {} has no template for {} {}{}", lib.dir.string(), to_string(c),
                                 b == Beast::none ? "" : std::string(to_string(b)), pinyin ? std::string(" ") + pinyin : ""));
  auto& list = by_distance.begin()->second;
  std::sort(list.begin(), list.end(), [](const Entry* x, const Entry* y) { return x->code < y->code; });
  return *list[pick % list.size()];
}

std::string class_label(const Entry& e) {
  if (e.category != Category::other)
    for (const auto& dc : detector_classes())
      if (dc.category == e.category && dc.beast == e.beast) return dc.label;
  return e.names.pinyin;
}

struct Placed {
  const Entry* entry;
  Eigen::Matrix4d T;        // template → building-local
  Vector3d lo, hi;          // building-local AABB
  double size;              // largest extent after scaling
  bool eave = false;        // sits at the eave (seen from outside and below)
  Vector3d outward = Vector3d::UnitX();
  Vector3d anchor = Vector3d::Zero();  // the roof point it follows when the roof is bent
  std::uint32_t face_begin = 0, face_end = 0;      // its faces in the scene mesh
  std::uint32_t vertex_begin = 0, vertex_end = 0;  // and its vertices
};

struct TemplateCache {
  const Library& lib;
  std::map<std::string, Mesh> meshes;
  const Mesh& get(const Entry& e) {
    auto it = meshes.find(e.code);
    if (it == meshes.end()) it = meshes.emplace(e.code, load_mesh(lib, e)).first;
    return it->second;
  }
  Vector3d extent(const Entry& e) {
    const auto [lo, hi] = get(e).local_bounds();
    return (hi - lo).cast<double>();
  }
};

Eigen::Matrix3d rot_z(double yaw) { return Eigen::AngleAxisd(yaw, Vector3d::UnitZ()).toRotationMatrix(); }

// Per-component size within the building's one size grade S: the common scale within ±2 % of S,
// the width and thickness ±2 % against the height (inside the proportion rules).
Vector3d vary_size(double S, CounterRng& rng) {
  const double c = S * (0.98 + 0.04 * rng.uniform());
  const double y = 0.98 + 0.04 * rng.uniform();  // y before x (draw_zyx)
  const double x = 0.98 + 0.04 * rng.uniform();
  return Vector3d(c * x, c * y, c);
}

// Settling: a tilt of 0.1–0.8° about a random horizontal axis.
Eigen::Matrix3d settle(CounterRng& rng) {
  const double axis = 2 * kPi * rng.uniform(), angle = (0.1 + 0.7 * rng.uniform()) * kPi / 180;
  return Eigen::AngleAxisd(angle, Vector3d(std::cos(axis), std::sin(axis), 0)).toRotationMatrix();
}

}  // namespace

int default_grade(const std::string& rt) {
  static const std::map<std::string, int> g = {{"DH", 9}, {"DG", 7}, {"DP", 5}, {"SH", 7}, {"SA", 5},
                                               {"SP", 3}, {"SO", 3}, {"SG", 1}, {"SF", 1}};
  auto it = g.find(rt);
  return it == g.end() ? 1 : it->second;
}

SynthSettings gate_of_supreme_harmony() {
  SynthSettings s;
  s.id = "taihemen";
  s.name = "Gate of Supreme Harmony (太和门)";
  s.roof_type = "DG";
  s.grade = 7;
  s.seed = 1420;
  return s;
}

// The roof's own geometry: slopes (tiled), ridge solids, walls and columns.

namespace {

constexpr double kWenShouSeat = 0.12;   // the seat block a wen shou stands on at the ridge end (m)
constexpr double kWenShouBite = 0.2;    // the main ridge runs this fraction of a wen shou's length into its mouth
constexpr double kWenShouMouth = 0.42;  // the main ridge's height as a fraction of the wen shou's (its mouth)

const Entry& wen_shou_of(const Library& lib, const std::string& rt, std::uint64_t pick) {
  return choose(lib, Category::wen_shou, Beast::none, nullptr, rt, pick);
}

// The main ridge sized to its wen shou: as high as its mouth, its solid stopping in the mouths.
void fit_main_ridge(Roof& roof, const Vector3d& wen_shou_extent) {
  if (roof.main_ridge < 0) return;
  roof.wen_shou_length = wen_shou_extent.x();
  roof.ridges[std::size_t(roof.main_ridge)].height = kWenShouMouth * wen_shou_extent.z();
}

struct WallRange {
  std::uint32_t begin = 0, end = 0;  // the walls' vertices (rigid when the roof is bent)
};

// The roof's own geometry: slopes (tiled), ridge solids (the main ridge between the wen shou's
// mouths, on seats under them), walls.
SceneMesh roof_scene(const Roof& roof, WallRange& walls) {
  SceneMesh scene;
  for (const auto& p : roof.slopes) add_slope(scene, p);
  for (std::size_t i = 0; i < roof.ridges.size(); ++i) {
    const Ridge& r = roof.ridges[i];
    const Vector3d d = (r.b - r.a).normalized();
    if (int(i) == roof.main_ridge && roof.wen_shou_length > 0) {
      const double into = 0.05 + (1 - kWenShouBite) * roof.wen_shou_length;
      add_ridge_solid(scene, r.a + d * into, r.b - d * into, r.up(), r.width, 0.3, r.height);
      add_ridge_solid(scene, r.a - d * 0.05, r.a + d * into, r.up(), r.width, 0.3, kWenShouSeat);
      add_ridge_solid(scene, r.b - d * into, r.b + d * 0.05, r.up(), r.width, 0.3, kWenShouSeat);
    } else {
      add_ridge_solid(scene, r.a - d * 0.05, r.b + d * 0.05, r.up(), r.width, 0.3, r.height);
    }
  }
  walls.begin = scene.vertex_count();
  for (const auto& [lo, hi] : roof.walls) add_box(scene, Eigen::Matrix3d::Identity(), Vector3d::Zero(), lo, hi);
  walls.end = scene.vertex_count();
  return scene;
}

// The decorative components by the library's rules and the notes on real roofs: wen shou at the
// main-ridge ends facing the ridge centre, the ridge in their mouths; the zou shou row and chui
// shou on every beast ridge (both eaves of a double-eave roof); chui shou on the gable ridges; tao
// shou on the corner beams, pitched up with them; tile ends along the eaves. One size grade S;
// every component settled by a small tilt. Each is added to the scene; `pick` chooses variants.
std::vector<Placed> place_components(const Library& lib, TemplateCache& cache, const SynthSettings& st, const Roof& roof,
                                     double S, SceneMesh& scene, CounterRng& rng, std::uint64_t pick) {
  std::vector<Placed> comps;
  // R: the template's rotation (before its scale); base: where its origin goes.
  auto place = [&](const Entry& e, const Eigen::Matrix3d& R, const Vector3d& base, bool eave, const Vector3d& outward,
                   const Vector3d& anchor) {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    const Vector3d size = vary_size(S, rng);  // before the settle (draw_zyx)
    T.topLeftCorner<3, 3>() = settle(rng) * R * size.asDiagonal();
    T.topRightCorner<3, 1>() = base;
    Placed p{&e, T, Vector3d::Zero(), Vector3d::Zero(), 0.0, eave, outward, anchor};
    p.face_begin = std::uint32_t(scene.mesh.faces.size());
    p.vertex_begin = scene.vertex_count();
    add_mesh(scene, cache.get(e), T);
    p.face_end = std::uint32_t(scene.mesh.faces.size());
    p.vertex_end = scene.vertex_count();
    comps.push_back(p);
  };
  auto len_of = [&](const Entry& e) { return S * cache.extent(e).x(); };
  auto yaw_of = [](const Vector3d& v) { return std::atan2(v.y(), v.x()); };
  // A component standing on a ridge at s metres from its end a, facing towards a; on a sloping
  // ridge it sits on a level seat block so that its whole base rests on the ridge.
  auto on_ridge = [&](const Ridge& r, const Entry& e, double s) {
    const Vector3d c = r.top(s);
    const Vector3d d = (r.b - r.a).normalized();
    const double half = 0.5 * len_of(e) * 1.1;
    const double rise = std::abs(d.z()) / std::max(0.2, d.head<2>().norm()) * half;
    const Vector3d base = c + Vector3d(0, 0, rise + 0.01);
    const Vector3d face = Vector3d(-d.x(), -d.y(), 0).normalized();
    const Eigen::Matrix3d R = rot_z(yaw_of(face));
    if (rise > 0.005) add_box(scene, R, base, Vector3d(-half - 0.02, -0.1, -2 * rise - 0.08), Vector3d(half + 0.02, 0.1, 0));
    place(e, R, base, false, face, r.a + d * s);
  };
  const std::string& rt = st.roof_type;
  if (roof.main_ridge >= 0) {
    const Ridge& mr = roof.ridges[std::size_t(roof.main_ridge)];
    const Entry& ws = wen_shou_of(lib, rt, pick);
    const double half = 0.5 * len_of(ws);
    const Vector3d d = (mr.b - mr.a).normalized(), seat(0, 0, kWenShouSeat);
    const Vector3d at_a = mr.a + d * (0.05 + half) + seat, at_b = mr.b - d * (0.05 + half) + seat;
    place(ws, rot_z(yaw_of(-d)), at_a, false, -d, at_a);  // head (template −x) towards the centre
    place(ws, rot_z(yaw_of(d)), at_b, false, d, at_b);
  }
  if (roof.apex) place(choose(lib, Category::other, Beast::none, "baoding", rt, pick), Eigen::Matrix3d::Identity(), *roof.apex, false,
                       Vector3d::UnitX(), *roof.apex);
  const Entry& cs = choose(lib, Category::chui_shou, Beast::none, nullptr, rt, pick);
  std::vector<const Entry*> row;
  for (int i = 0; i <= st.grade; ++i) row.push_back(&choose(lib, Category::zou_shou, ridge_row_order()[std::size_t(i)].beast, nullptr, rt, pick));
  for (int ri : roof.beast_ridges) {
    const Ridge& r = roof.ridges[std::size_t(ri)];
    double s = 0.45 * S;
    for (const Entry* e : row) {
      const double len = len_of(*e);
      on_ridge(r, *e, s + len / 2);
      s += len + 0.24 * S;
    }
    const double len = len_of(cs);
    if (s + 0.1 * S + len > r.length() - 0.2)
      throw UsageError(fmt::format("synth: the ridge ({:.1f} m) is too short for grade {}", r.length(), st.grade));
    on_ridge(r, cs, s + 0.1 * S + len / 2);
  }
  for (int ri : roof.gable_ridges) on_ridge(roof.ridges[std::size_t(ri)], cs, 0.35 * S + len_of(cs) / 2);
  if (!roof.corners.empty()) {
    const Entry& ts = choose(lib, Category::tao_shou, Beast::none, nullptr, rt, pick);
    const double len = len_of(ts), h = S * cache.extent(ts).z();
    for (const Corner& c : roof.corners) {
      const double pitch = (4 + 6 * rng.uniform()) * kPi / 180;  // nose up with the corner beam
      const Eigen::Matrix3d R = rot_z(yaw_of(c.outward)) * Eigen::AngleAxisd(-pitch, Vector3d::UnitY()).toRotationMatrix();
      const Vector3d pivot(c.p.x(), c.p.y(), c.p.z() - 0.15 * S - 0.5 * h);
      add_box(scene, R, pivot, Vector3d(-1.6, -0.11 * S, -0.12 * S), Vector3d(0.05, 0.11 * S, 0.12 * S));
      place(ts, R, pivot + R * Vector3d(0.5 * len, 0, -0.5 * h), true, c.outward, c.p);
    }
  }
  if (st.tile_ends) {
    const Entry& gt = choose(lib, Category::other, Beast::none, "goutou", rt, pick);
    const double len = len_of(gt), h = S * cache.extent(gt).z();
    for (const Eave& e : roof.eaves) {
      const Vector3d m = 0.5 * (e.a + e.b);
      place(gt, rot_z(yaw_of(e.outward)), m + e.outward * (0.5 * len) - Vector3d(0, 0, 0.6 * h), true, e.outward, m);
    }
  }
  return comps;
}

// The exact building-local box and size of a placed component, from its vertices in the scene.
void refresh_bounds(Placed& p, const SceneMesh& scene) {
  Vector3d lo = Vector3d::Constant(1e300), hi = -lo;
  for (std::uint32_t v = p.vertex_begin; v < p.vertex_end; ++v) {
    const Vector3d x = scene.mesh.vertices[v].cast<double>();
    lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
  }
  p.lo = lo, p.hi = hi, p.size = (hi - lo).maxCoeff();
}

// Bends the straight-sloped roof (举架 sag, corner lift): roof vertices move with the deformation,
// walls stay, each component moves rigidly with its anchor.
void bend_roof(SceneMesh& scene, const Roof& roof, std::vector<Placed>& comps, const WallRange& walls) {
  std::vector<char> rigid(scene.mesh.vertices.size(), 0);
  std::fill(rigid.begin() + walls.begin, rigid.begin() + walls.end, 1);
  for (const Placed& p : comps) std::fill(rigid.begin() + p.vertex_begin, rigid.begin() + p.vertex_end, 1);
  for (std::size_t v = 0; v < rigid.size(); ++v)
    if (!rigid[v]) scene.mesh.vertices[v] = roof.deform(scene.mesh.vertices[v].cast<double>()).cast<float>();
  for (Placed& p : comps) {
    const Vector3d shift = roof.deform(p.anchor) - p.anchor;
    for (std::uint32_t v = p.vertex_begin; v < p.vertex_end; ++v) scene.mesh.vertices[v] += shift.cast<float>();
    p.T.topRightCorner<3, 1>() += shift;
    p.anchor += shift;
  }
}

// The paved ground about the building (z = 0), a square of half size `half`.
void add_ground(SceneMesh& scene, double half) {
  const std::uint32_t a = scene.add_vertex({-half, -half, 0}), b = scene.add_vertex({half, -half, 0});
  const std::uint32_t c = scene.add_vertex({half, half, 0}), d = scene.add_vertex({-half, half, 0});
  scene.tri(a, b, c);
  scene.tri(a, c, d);
}

// Clutter of an old roof's surroundings: trees near the building, grass tufts on the tiles.
void add_vegetation(SceneMesh& scene, const Roof& roof, CounterRng& rng) {
  const int trees = int(rng.below(4));
  for (int k = 0; k < trees; ++k) {
    const double az = 2 * kPi * rng.uniform(), gap = 3 + 5 * rng.uniform();
    const Vector3d dir(std::cos(az), std::sin(az), 0);
    const double reach = std::min(roof.extent.x() / std::max(1e-9, std::abs(dir.x())), roof.extent.y() / std::max(1e-9, std::abs(dir.y())));
    const double crown_radius = 2 + 1.5 * rng.uniform();  // before the height (draw_zyx)
    add_tree(scene, dir * (reach + gap), 6 + 6 * rng.uniform(), crown_radius, rng);
  }
  const int tufts = 3 + int(rng.below(6));
  for (int k = 0; k < tufts; ++k) {
    const auto& poly = roof.slopes[std::size_t(rng.below(roof.slopes.size()))];
    Vector3d p = Vector3d::Zero();
    double wsum = 0;
    for (const Vector3d& v : poly) {
      const double w = rng.uniform() + 0.05;
      p += w * v, wsum += w;
    }
    add_tuft(scene, roof.deform(p / wsum), 0.15 + 0.25 * rng.uniform(), rng);
  }
}

// The detector's false-positive sites (bare ridge stretches and slope centres, as a detector might
// flag them), building-local.
std::vector<std::pair<Vector3d, double>> false_positive_sites(const SynthSettings& st, const Roof& roof, CounterRng& rng) {
  std::vector<std::pair<Vector3d, double>> sites;
  for (int k = 0; k < st.false_positives; ++k) {
    Vector3d c;
    if (k % 2 == 0 && roof.main_ridge >= 0) {
      const Ridge& mr = roof.ridges[std::size_t(roof.main_ridge)];
      c = mr.top(mr.length() * (0.35 + 0.3 * rng.uniform())) + Vector3d(0, 0, 0.15);
    } else {
      const auto& sl = roof.slopes[std::size_t(rng.below(std::min<std::size_t>(2, roof.slopes.size())))];
      c = Vector3d::Zero();
      for (const auto& p : sl) c += p;
      c /= double(sl.size());
    }
    sites.emplace_back(roof.deform(c), 0.25 + 0.2 * rng.uniform());
  }
  return sites;
}

// The building turned on the site by `yaw` about its centre: scene, components and sites.
void turn_on_site(double yaw, SceneMesh& scene, std::vector<Placed>& comps, std::vector<std::pair<Vector3d, double>>& sites) {
  const Eigen::Matrix3d R = rot_z(yaw);
  const Eigen::Matrix3f Rf = R.cast<float>();
  for (auto& v : scene.mesh.vertices) v = Rf * v;
  for (Placed& p : comps) {
    p.T.topLeftCorner<3, 3>() = R * p.T.topLeftCorner<3, 3>();
    p.T.topRightCorner<3, 1>() = R * p.T.topRightCorner<3, 1>();
    p.outward = R * p.outward;
    p.anchor = R * p.anchor;
    refresh_bounds(p, scene);
  }
  for (auto& s : sites) s.first = R * s.first;
}

}  // namespace

struct SimulatedDetector {
  nlohmann::ordered_json truth, detections;
};

// truth.json of the placed components and a detector's output over them: misses, box noise,
// low confidences, confused classes and false positives at the survey's false-positive sites.
SimulatedDetector simulate_detector(const Library& lib, const SynthSettings& st, const std::vector<Placed>& comps,
                                    const std::vector<std::pair<Vector3d, double>>& fp_sites, const Vector3d& origin,
                                    CounterRng& rng, std::uint64_t pick) {
  const std::string& rt = st.roof_type;
  auto to_world = [&](const Eigen::Matrix4d& T) {
    Eigen::Matrix4d W = T;
    W.topRightCorner<3, 1>() += origin;
    return W;
  };
  auto v3 = [](const Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); };
  nlohmann::ordered_json truth;
  truth["building"] = st.id;
  truth["roof_type"] = rt;
  truth["grade"] = st.grade;
  truth["offset"] = v3(origin);
  truth["components"] = nlohmann::json::array();
  nlohmann::ordered_json det;
  det["detector"] = "jishou synth (simulated detector)";
  det["detections"] = nlohmann::json::array();
  auto same_kind = [&](const Entry& e) {
    std::vector<const Entry*> alts;
    for (const Entry& o : lib.entries)
      if (o.category == e.category && o.code != e.code && o.code.substr(0, 2) == e.code.substr(0, 2) &&
          (e.category != Category::other || o.names.pinyin == e.names.pinyin))
        alts.push_back(&o);
    return alts;
  };
  int det_id = 0;
  for (const Placed& p : comps) {
    truth["components"].push_back({{"code", p.entry->code}, {"class", class_label(*p.entry)}, {"T", matrix_json(to_world(p.T))}});
    if (rng.uniform() < st.miss_rate) continue;
    const double sigma = 0.05 * p.size;
    Vector3d lo = p.lo + origin, hi = p.hi + origin;
    for (int a = 0; a < 3; ++a) {
      lo(a) += sigma * rng.normal();
      hi(a) += sigma * rng.normal();
      if (hi(a) < lo(a) + 0.02) std::swap(lo(a), hi(a)), hi(a) = std::max(hi(a), lo(a) + 0.02);
    }
    std::vector<const Entry*> alts = same_kind(*p.entry);
    for (std::size_t i = 0; i + 1 < alts.size(); ++i) std::swap(alts[i], alts[i + rng.below(alts.size() - i)]);
    nlohmann::ordered_json d;
    d["id"] = fmt::format("d{:03d}", det_id++);
    const double u = rng.uniform();
    std::vector<std::pair<std::string, double>> types;
    if (u < st.wrong_class_rate && !alts.empty()) {  // wrong top class, the true one second
      const double c = 0.3 + 0.15 * rng.uniform();
      types = {{alts[0]->code, c}, {p.entry->code, c - 0.05 - 0.1 * rng.uniform()}};
    } else if (u < st.wrong_class_rate + st.low_confidence_rate) {
      types = {{p.entry->code, 0.25 + 0.2 * rng.uniform()}};
    } else {
      types = {{p.entry->code, 0.6 + 0.39 * rng.uniform()}};
    }
    for (std::size_t i = types.size() == 2 ? 1 : 0; i < alts.size() && types.size() < 3; ++i)
      types.push_back({alts[i]->code, 0.02 + 0.1 * rng.uniform() * (1 - types[0].second)});
    d["code"] = types[0].first;
    d["confidence"] = std::round(types[0].second * 1000) / 1000;
    d["alternatives"] = nlohmann::json::array();
    for (std::size_t i = 1; i < types.size(); ++i)
      d["alternatives"].push_back({{"code", types[i].first}, {"confidence", std::round(types[i].second * 1000) / 1000}});
    d["box"] = {{"min", v3(lo)}, {"max", v3(hi)}};
    det["detections"].push_back(d);
  }
  for (const auto& [c, size] : fp_sites) {
    const Entry& e = choose(lib, Category::zou_shou, ridge_row_order()[rng.below(std::size_t(st.grade) + 1)].beast, nullptr, rt, pick);
    nlohmann::ordered_json d;
    d["id"] = fmt::format("d{:03d}", det_id++);
    d["code"] = e.code;
    d["confidence"] = std::round((0.25 + 0.3 * rng.uniform()) * 1000) / 1000;
    d["alternatives"] = nlohmann::json::array();
    const Vector3d w = c + origin;
    d["box"] = {{"min", v3(w - Vector3d(size / 2, size / 2, size / 2))}, {"max", v3(w + Vector3d(size / 2, size / 2, size / 2))}};
    det["detections"].push_back(d);
  }

  return {truth, det};
}

namespace {

// The building's box on the site (its first `built` scene vertices: no ground, no trees) and
// what the survey needs of it.
SiteBox site_box(const SceneMesh& scene, std::uint32_t built, const Roof& roof, double yaw) {
  SiteBox site{Vector3d::Constant(1e300), Vector3d::Constant(-1e300), roof.bands.front().z_eave, yaw, roof.extent.head<2>()};
  for (std::uint32_t v = 0; v < built; ++v) {
    site.lo = site.lo.cwiseMin(scene.mesh.vertices[v].cast<double>());
    site.hi = site.hi.cwiseMax(scene.mesh.vertices[v].cast<double>());
  }
  return site;
}

// What the close survey aims at: every component and every false-positive site.
std::vector<CloseTarget> close_targets(const std::vector<Placed>& comps, const std::vector<std::pair<Vector3d, double>>& fp_sites) {
  std::vector<CloseTarget> targets;
  for (const Placed& p : comps) targets.push_back({0.5 * (p.lo + p.hi), p.size, p.eave, p.outward});
  for (const auto& [c, size] : fp_sites) targets.push_back({c, size, false, Vector3d::UnitX()});
  return targets;
}

// truth.json's record of the building's shape and survey: size grade, heading, survey, the bands'
// sag and corner lift.
void add_shape_truth(nlohmann::ordered_json& truth, const SynthSettings& st, double S, double yaw_deg, const Roof& roof) {
  truth["size_grade"] = S;
  truth["site_yaw_deg"] = yaw_deg;
  truth["survey"] = {{"kind", st.survey}, {"spacing_m", st.survey == "uav" ? st.survey_spacing : 0.0}, {"clutter", st.clutter}};
  truth["roof_shape"] = nlohmann::json::array();
  for (const Band& b : roof.bands)
    truth["roof_shape"].push_back({{"eave_z", b.z_eave}, {"top_z", b.z_top}, {"sag", b.sag}, {"upturn_m", b.upturn}});
}

}  // namespace

SynthReport synth_building(const Library& lib, const SynthSettings& st, const fs::path& dir) {
  if (roof_index(st.roof_type) == 0 && st.roof_type != "DH")
    throw UsageError(fmt::format("synth: '{}' is not a roof type (DH DG DP SH SA SP SO SG SF)", st.roof_type));
  {
    const RuleCheck rc = check_ridge_count(st.roof_type, st.grade);
    if (!rc.ok) throw UsageError(fmt::format("synth: grade {}: {}", st.grade, rc.reasons.front()));
  }
  const SurveySettings survey = survey_settings(st);
  // One random stream through every stage, in this order (the outputs depend on it).
  CounterRng rng(st.seed, 0x5E7A);
  const double S = st.size_grade > 0 ? st.size_grade : kSizeGradeLo + (kSizeGradeHi - kSizeGradeLo) * rng.uniform();
  const double yaw_deg = std::isnan(st.site_yaw_deg) ? 360 * rng.uniform() : st.site_yaw_deg;
  Roof roof = build_roof(st.roof_type, st.grade, S, rng);
  const std::uint64_t pick = rng.next_u64();
  TemplateCache cache{lib, {}};  // each template mesh loaded once per building
  if (roof.main_ridge >= 0) fit_main_ridge(roof, S * cache.extent(wen_shou_of(lib, st.roof_type, pick)));
  WallRange walls;
  SceneMesh scene = roof_scene(roof, walls);
  std::vector<Placed> comps = place_components(lib, cache, st, roof, S, scene, rng, pick);
  bend_roof(scene, roof, comps, walls);
  std::vector<std::pair<Vector3d, double>> fp_sites = false_positive_sites(st, roof, rng);
  const std::uint32_t built = scene.vertex_count();
  add_ground(scene, roof.extent.head<2>().norm() + kGroundReach);
  if (st.clutter) add_vegetation(scene, roof, rng);
  turn_on_site(yaw_deg * kPi / 180, scene, comps, fp_sites);
  const Vector3d origin = st.offset + Vector3d(st.position.x(), st.position.y(), 0);
  const SiteBox site = site_box(scene, built, roof, yaw_deg * kPi / 180);
  const std::vector<CloseTarget> targets = close_targets(comps, fp_sites);
  const Cloud cloud = survey_scene(scene.mesh, st.id, site, targets, survey, origin);
  SimulatedDetector sim = simulate_detector(lib, st, comps, fp_sites, origin, rng, pick);
  nlohmann::ordered_json& truth = sim.truth;
  const nlohmann::ordered_json& det = sim.detections;
  add_shape_truth(truth, st, S, yaw_deg, roof);
  const std::string& rt = st.roof_type;
  fs::create_directories(dir);
  SynthPhotoReport photos;
  if (st.photos) {
    std::vector<SynthPhotoComponent> pc;
    for (const Placed& p : comps) {
      std::string label = class_label(*p.entry);
      bool detectable = false;
      for (const auto& dc : detector_classes()) detectable = detectable || label == dc.label;
      pc.push_back({detectable ? label : "", p.face_begin, p.face_end, p.lo, p.hi, p.eave, p.outward});
    }
    SynthPhotoSettings ps;
    ps.seed = st.seed;
    ps.width = st.photo_width;
    ps.height = st.photo_height;
    ps.focal = 0.875 * st.photo_width;
    ps.miss_rate = st.miss_rate;
    ps.low_confidence_rate = st.low_confidence_rate;
    ps.wrong_class_rate = st.wrong_class_rate;
    ps.false_positives = st.false_positives;
    const Vector3d extent(std::max(-site.lo.x(), site.hi.x()), std::max(-site.lo.y(), site.hi.y()), site.hi.z());
    photos = write_synth_photos(scene.mesh, pc, origin, extent, ps, dir);
    truth["image_boxes"] = photos.box_truth;
  }
  write_cloud_ply(dir / "scan.ply", cloud);
  write_text_atomic(dir / "truth.json", truth.dump(1) + "\n");
  write_text_atomic(dir / "detections.json", det.dump(1) + "\n");
  const std::string name = st.name.empty() ? fmt::format("{} hall {}", rt, st.id) : st.name;
  std::string name_escaped;
  for (char ch : name) {
    if (ch == '"' || ch == '\\') name_escaped += '\\';
    name_escaped += ch;
  }
  write_text_atomic(dir / "building.toml",
                    fmt::format("# synthetic building written by jishou synth (seed {})\n"
                                "name = \"{}\"\nroof_type = \"{}\"\ngrade = {}\ncloud = \"scan.ply\"\n"
                                "detections = \"detections.json\"\ntruth = \"truth.json\"\n"
                                "# the synthetic survey frame is laid out like CGCS2000 / 3-degree Gauss-Kruger CM 117E (Beijing)\n"
                                "crs = \"EPSG:4548\"\n{}",
                                st.seed, name_escaped, rt, st.grade,
                                st.photos ? "# photos: `jishou run` takes them (and the image boxes) over detections.json\n"
                                            "images = \"images\"\ncameras = \"sparse\"\nimage_boxes = \"image_boxes.json\"\n"
                                          : ""));
  SynthReport rep;
  rep.dir = dir;
  rep.components = comps.size();
  rep.detections = det["detections"].size();
  rep.points = cloud.size();
  rep.photos = photos.photos;
  rep.image_boxes = photos.boxes;
  return rep;
}

ComplexReport synth_complex(const Library& lib, int n, std::uint64_t seed, const fs::path& dir, const SynthSettings& base) {
  if (n < 1 || n > 500) throw UsageError(fmt::format("synth: --complex {}: give 1..500 buildings", n));
  ComplexReport rep;
  CounterRng rng(seed, 0xC0C0);
  const auto types = roof_type_table();
  std::vector<int> order(types.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = int(i);
  for (std::size_t i = 0; i + 1 < order.size(); ++i) std::swap(order[i], order[i + rng.below(order.size() - i)]);
  std::string list;
  const int cols = int(std::ceil(std::sqrt(double(n))));
  // The site's axis off the survey grid; halls stand along it or across it (side halls).
  const double site_yaw = std::isnan(base.site_yaw_deg) ? 90 * rng.uniform() : base.site_yaw_deg;
  for (int b = 0; b < n; ++b) {
    SynthSettings s = base;
    s.roof_type = types[std::size_t(order[std::size_t(b) % order.size()])].code;
    const int max_grade = default_grade(s.roof_type);
    s.grade = 1 + 2 * int(rng.below(std::uint64_t(max_grade / 2 + 1)));
    s.seed = mix64(seed * 1000003 + std::uint64_t(b));
    s.id = fmt::format("b{:03d}_{}", b + 1, s.roof_type);
    s.name = fmt::format("hall {} ({})", b + 1, types[std::size_t(order[std::size_t(b) % order.size()])].english);
    s.position = Vector2d(kComplexPitch * (b % cols), kComplexPitch * (b / cols));
    s.site_yaw_deg = site_yaw + 90.0 * double(rng.below(2));
    rep.buildings.push_back(synth_building(lib, s, dir / s.id));
    list += fmt::format("  \"{}\",\n", s.id);
  }
  rep.manifest = dir / "complex.toml";
  write_text_atomic(rep.manifest, fmt::format("# synthetic complex written by jishou synth (seed {})\nname = \"synthetic "
                                              "complex {}\"\nbuildings = [\n{}]\n",
                                              seed, seed, list));
  return rep;
}

}  // namespace jishou
