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
#include "synth/synth_photos.hpp"

namespace jishou {
namespace fs = std::filesystem;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

constexpr double kPi = 3.14159265358979323846;

// ---- mesh building ------------------------------------------------------------------------------

struct SceneMesh {
  Mesh mesh;  // building-local frame: centre of the footprint at the origin, ground z = 0
  std::uint32_t add_vertex(const Vector3d& p) {
    mesh.vertices.push_back(p.cast<float>());
    return std::uint32_t(mesh.vertices.size() - 1);
  }
  void tri(std::uint32_t a, std::uint32_t b, std::uint32_t c) { mesh.faces.push_back({a, b, c}); }
};

// A triangle split into k×k sub-triangles (edges ≤ max_edge), each vertex displaced along the
// plane normal by a sinusoid across `tile_dir` (rows of cover tiles).
void add_tiled_triangle(SceneMesh& s, const Vector3d& a, const Vector3d& b, const Vector3d& c, const Vector3d& tile_dir,
                        double amplitude, double period, double max_edge = 0.25) {
  const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
  const int k = std::max(1, int(std::ceil(longest / max_edge)));
  Vector3d n = (b - a).cross(c - a);
  if (n.norm() < 1e-12) return;
  n.normalize();
  std::vector<std::uint32_t> idx;  // row i (0..k), column j (0..k-i)
  std::vector<int> row_start;
  for (int i = 0; i <= k; ++i) {
    row_start.push_back(int(idx.size()));
    for (int j = 0; j <= k - i; ++j) {
      const double u = double(i) / k, v = double(j) / k;
      Vector3d p = a + u * (b - a) + v * (c - a);
      p += n * (amplitude * std::sin(2 * kPi * p.dot(tile_dir) / period));
      idx.push_back(s.add_vertex(p));
    }
  }
  auto at = [&](int i, int j) { return idx[std::size_t(row_start[std::size_t(i)] + j)]; };
  for (int i = 0; i < k; ++i)
    for (int j = 0; j < k - i; ++j) {
      s.tri(at(i, j), at(i + 1, j), at(i, j + 1));
      if (j + 1 < k - i) s.tri(at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
    }
}

// A convex planar polygon as a tiled fan; tiles run down the slope (sinusoid across the fall line).
void add_slope(SceneMesh& s, const std::vector<Vector3d>& poly, double amplitude = 0.02, double period = 0.3) {
  Vector3d n = Vector3d::Zero();
  for (std::size_t i = 1; i + 1 < poly.size(); ++i) n += (poly[i] - poly[0]).cross(poly[i + 1] - poly[0]);
  Vector3d across = Vector3d::UnitZ().cross(n);  // horizontal, along the eave
  if (across.norm() < 1e-9) across = Vector3d::UnitX();
  across.normalize();
  for (std::size_t i = 1; i + 1 < poly.size(); ++i)
    add_tiled_triangle(s, poly[0], poly[i], poly[i + 1], across, amplitude, period);
}

void add_box(SceneMesh& s, const Eigen::Matrix3d& R, const Vector3d& t, const Vector3d& lo, const Vector3d& hi) {
  std::uint32_t v[8];
  for (int i = 0; i < 8; ++i)
    v[i] = s.add_vertex(R * Vector3d((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z()) + t);
  const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (const auto& q : f) s.tri(v[q[0]], v[q[1]], v[q[2]]);
}

void add_mesh(SceneMesh& s, const Mesh& m, const Eigen::Matrix4d& T) {
  const auto base = std::uint32_t(s.mesh.vertices.size());
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    s.mesh.vertices.push_back((T.topLeftCorner<3, 3>() * m.vertex(i) + T.topRightCorner<3, 1>()).cast<float>());
  for (const auto& f : m.faces) s.mesh.faces.push_back({base + f[0], base + f[1], base + f[2]});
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

struct Roof {
  std::vector<std::vector<Vector3d>> slopes;
  std::vector<Ridge> ridges;
  std::vector<int> beast_ridges;   // ridges that carry immortal + zou shou + chui shou (a = outer end)
  std::vector<int> gable_ridges;   // gable-and-hip: chui shou only, near their lower end a
  int main_ridge = -1;             // wen shou at both ends
  std::vector<Eave> eaves;
  std::vector<Corner> corners;     // tao shou on the corner beams
  std::optional<Vector3d> apex;    // pyramids: bao ding
  std::vector<std::pair<Vector3d, Vector3d>> walls;  // boxes (lo, hi)
  Vector3d extent = Vector3d::Zero();  // footprint half-sizes and top height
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
  r.slopes.push_back({{-x, -y, d.He}, {x, -y, d.He}, {a, -yg, Hg}, {a, 0, Hr}, {-a, 0, Hr}, {-a, -yg, Hg}});
  r.slopes.push_back({{x, y, d.He}, {-x, y, d.He}, {-a, yg, Hg}, {-a, 0, Hr}, {a, 0, Hr}, {a, yg, Hg}});
  r.slopes.push_back({{x, -y, d.He}, {x, y, d.He}, {a, yg, Hg}, {a, -yg, Hg}});
  r.slopes.push_back({{-x, y, d.He}, {-x, -y, d.He}, {-a, -yg, Hg}, {-a, yg, Hg}});
  r.slopes.push_back({{a, -yg, Hg}, {a, yg, Hg}, {a, 0, Hr}});    // gable triangles (flat)
  r.slopes.push_back({{-a, yg, Hg}, {-a, -yg, Hg}, {-a, 0, Hr}});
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

// Gable roofs (SO overhanging, SG round ridge, SF flush): two slopes, gable ridges on the four
// gable edges (outer end at the eave).
void gable_roof(Roof& r, const Dims& d, double overhang) {
  const double x = d.L / 2 + overhang, y = d.D / 2, Hr = d.He + y * std::tan(d.pitch);
  r.slopes.push_back({{-x, -y, d.He}, {x, -y, d.He}, {x, 0, Hr}, {-x, 0, Hr}});
  r.slopes.push_back({{x, y, d.He}, {-x, y, d.He}, {-x, 0, Hr}, {x, 0, Hr}});
  const double xw = d.L / 2;
  r.slopes.push_back({{xw, -y + 0.6, d.He}, {xw, y - 0.6, d.He}, {xw, 0, Hr - 0.3}});  // gable walls
  r.slopes.push_back({{-xw, y - 0.6, d.He}, {-xw, -y + 0.6, d.He}, {-xw, 0, Hr - 0.3}});
  r.main_ridge = int(r.ridges.size());
  r.ridges.push_back({{-x + 0.2, 0, Hr}, {x - 0.2, 0, Hr}, 0.4, 0.5});
  for (int sx : {-1, 1})
    for (int sy : {-1, 1}) {
      r.beast_ridges.push_back(int(r.ridges.size()));
      r.ridges.push_back({{sx * (x - 0.2), sy * y, d.He}, {sx * (x - 0.2), 0, Hr}});
    }
  r.extent = Vector3d(x, y, Hr);
}

// The lower skirt of a double-eave roof: from the lower eave rectangle up to the upper walls.
void lower_skirt(Roof& r, const Dims& lower, double inset) {
  const double x = lower.L / 2, y = lower.D / 2, z = lower.He;
  const double xi = x - inset, yi = y - inset, zi = z + inset * std::tan(lower.pitch);
  r.slopes.push_back({{-x, -y, z}, {x, -y, z}, {xi, -yi, zi}, {-xi, -yi, zi}});
  r.slopes.push_back({{x, y, z}, {-x, y, z}, {-xi, yi, zi}, {xi, yi, zi}});
  r.slopes.push_back({{x, -y, z}, {x, y, z}, {xi, yi, zi}, {xi, -yi, zi}});
  r.slopes.push_back({{-x, y, z}, {-x, -y, z}, {-xi, -yi, zi}, {-xi, yi, zi}});
  for (int sx : {-1, 1})
    for (int sy : {-1, 1}) r.ridges.push_back({{sx * x, sy * y, z}, {sx * xi, sy * yi, zi}, 0.25, 0.25});
}

struct RoofPlan {
  Roof roof;
  double top = 0;
};

Roof build_roof(const std::string& type, int grade, CounterRng& rng) {
  Roof r;
  const bool dbl = type[0] == 'D';
  const char form = type[1];  // H hip, G gable-and-hip (DG), A gable-and-hip (SA), P pyramid, O G F gables
  const bool hip_form = form == 'H', gh_form = (type == "DG" || type == "SA"), pyr = form == 'P';
  // Sizes: long enough for the beast row (slot pitch ~0.45 m) plus the chui shou.
  // Beast-ridge length needed by the row, and the half depth that gives it for this roof form.
  const double row = 0.42 * (grade + 1) + 2.0;
  const double half = gh_form ? row / 0.62 : (hip_form || pyr) ? row / 1.3 : row * 0.95;
  double D = std::max(8.0, 2 * half + (dbl ? 2.4 : 0.0)) + 1.5 * rng.uniform();
  double L = pyr ? D : D * (1.6 + 0.3 * rng.uniform());
  const double pitch = (28 + 6 * rng.uniform()) * kPi / 180;
  const double ov = 1.2;  // eave overhang over the walls
  double He = 4.5 + rng.uniform();
  if (dbl) {
    const double inset = 2.4;
    Dims lower{L, D, He, pitch * 0.8};
    lower_skirt(r, lower, inset);
    add_eaves_of(r, lower, false, 1);
    add_corners_of(r, lower);
    const double zi = He + inset * std::tan(lower.pitch);
    L -= 2 * (inset - ov);
    D -= 2 * (inset - ov);
    const double He2 = zi + 2.2;
    r.walls.push_back({Vector3d(-L / 2 + ov, -D / 2 + ov, zi - 0.5), Vector3d(L / 2 - ov, D / 2 - ov, He2)});
    He = He2;
  }
  const Dims up{L, D, He, pitch};
  if (hip_form) hip_roof(r, up);
  else if (gh_form) gable_hip_roof(r, up);
  else if (pyr) pyramid_roof(r, up);
  else gable_roof(r, up, form == 'O' ? 0.5 : 0.0);
  const bool gable = !hip_form && !gh_form && !pyr;
  add_eaves_of(r, up, gable, gable ? 2 : 1);
  if (!gable) add_corners_of(r, up);
  const double wx = (dbl ? L + 2 * (2.4 - ov) : L) / 2 - ov, wy = (dbl ? D + 2 * (2.4 - ov) : D) / 2 - ov;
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
  std::uint32_t face_begin = 0, face_end = 0;  // its faces in the scene mesh
};

struct TemplateCache {
  const Library& lib;
  std::map<std::string, Mesh> meshes;
  const Mesh& get(const Entry& e) {
    auto it = meshes.find(e.code);
    if (it == meshes.end()) it = meshes.emplace(e.code, load_mesh(lib, e)).first;
    return it->second;
  }
};

Eigen::Matrix4d pose(double yaw, const Vector3d& s, const Vector3d& t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(yaw, Vector3d::UnitZ()).toRotationMatrix() * s.asDiagonal();
  T.topRightCorner<3, 1>() = t;
  return T;
}

// Per-component size variation within the proportion rules: common scale ±8 %, the width and
// thickness ±3 % against the height (inside kProportionTolerance around the template's ratio).
Vector3d vary_size(CounterRng& rng) {
  const double c = 0.92 + 0.16 * rng.uniform();
  return Vector3d(c * (0.97 + 0.06 * rng.uniform()), c * (0.97 + 0.06 * rng.uniform()), c);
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
SceneMesh roof_scene(const Roof& roof) {
  SceneMesh scene;
  for (const auto& p : roof.slopes) add_slope(scene, p);
  for (const auto& r : roof.ridges) {
    const Vector3d d = (r.b - r.a).normalized(), z = r.up(), y = z.cross(d);
    Eigen::Matrix3d R;
    R << d, y, z;
    add_box(scene, R, r.a, Vector3d(-0.05, -r.width / 2, -0.3), Vector3d(r.length() + 0.05, r.width / 2, r.height));
  }
  for (const auto& [lo, hi] : roof.walls) add_box(scene, Eigen::Matrix3d::Identity(), Vector3d::Zero(), lo, hi);

  return scene;
}

// The decorative components by the library's rules: wen shou at the main-ridge ends, the zou shou
// row and chui shou on every beast ridge, chui shou on the gable ridges, tao shou under the eave
// corners, tile ends along the eaves. Each is added to the scene; `pick` chooses the variants.
std::vector<Placed> place_components(const Library& lib, const SynthSettings& st, const Roof& roof, SceneMesh& scene,
                                     CounterRng& rng, std::uint64_t pick) {
  TemplateCache cache{lib, {}};
  std::vector<Placed> comps;
  auto place = [&](const Entry& e, double yaw, const Vector3d& base, bool eave, const Vector3d& outward) {
    const Mesh& m = cache.get(e);
    const Vector3d s = vary_size(rng);
    const Eigen::Matrix4d T = pose(yaw, s, base);
    const auto [mlo, mhi] = m.local_bounds();
    Vector3d lo = Vector3d::Constant(1e300), hi = -lo;
    for (int i = 0; i < 8; ++i) {
      const Vector3d c((i & 1) ? mhi.x() : mlo.x(), (i & 2) ? mhi.y() : mlo.y(), (i & 4) ? mhi.z() : mlo.z());
      const Vector3d w = T.topLeftCorner<3, 3>() * (c + m.origin) + T.topRightCorner<3, 1>();
      lo = lo.cwiseMin(w);
      hi = hi.cwiseMax(w);
    }
    const auto f0 = std::uint32_t(scene.mesh.faces.size());
    add_mesh(scene, m, T);
    comps.push_back({&e, T, lo, hi, (hi - lo).maxCoeff(), eave, outward, f0, std::uint32_t(scene.mesh.faces.size())});
  };
  auto extent_x = [&](const Entry& e) {
    const auto [lo, hi] = cache.get(e).local_bounds();
    return double(hi.x() - lo.x());
  };
  auto yaw_of = [](const Vector3d& v) { return std::atan2(v.y(), v.x()); };
  // A component standing on a ridge at s metres from its end a, facing towards a; on a sloping
  // ridge it sits on a level seat block so that its whole base rests on the ridge.
  auto on_ridge = [&](const Ridge& r, const Entry& e, double s) {
    const Vector3d c = r.top(s);
    const Vector3d d = (r.b - r.a).normalized();
    const double half = 0.5 * extent_x(e) * 1.1;
    const double rise = std::abs(d.z()) / std::max(0.2, d.head<2>().norm()) * half;
    const Vector3d base = c + Vector3d(0, 0, rise + 0.01);
    const Vector3d face = Vector3d(-d.x(), -d.y(), 0);
    const double yaw = yaw_of(face);
    if (rise > 0.005) {
      const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Vector3d::UnitZ()).toRotationMatrix();
      add_box(scene, R, base, Vector3d(-half - 0.02, -0.1, -2 * rise - 0.08), Vector3d(half + 0.02, 0.1, 0));
    }
    place(e, yaw, base, false, face.normalized());
  };
  const std::string& rt = st.roof_type;
  if (roof.main_ridge >= 0) {
    const Ridge& mr = roof.ridges[std::size_t(roof.main_ridge)];
    const Entry& ws = choose(lib, Category::wen_shou, Beast::none, nullptr, rt, pick);
    const double half = 0.5 * extent_x(ws);
    const Vector3d d = (mr.b - mr.a).normalized();
    place(ws, yaw_of(d), mr.top(half + 0.05), false, -d);                 // at a, facing the ridge centre
    place(ws, yaw_of(-d), mr.top(mr.length() - half - 0.05), false, d);   // at b
  }
  if (roof.apex) place(choose(lib, Category::other, Beast::none, "baoding", rt, pick), 0.0, *roof.apex, false, Vector3d::UnitX());
  const Entry& cs = choose(lib, Category::chui_shou, Beast::none, nullptr, rt, pick);
  std::vector<const Entry*> row;
  for (int i = 0; i <= st.grade; ++i) row.push_back(&choose(lib, Category::zou_shou, ridge_row_order()[std::size_t(i)].beast, nullptr, rt, pick));
  for (int ri : roof.beast_ridges) {
    const Ridge& r = roof.ridges[std::size_t(ri)];
    double s = 0.45;
    for (const Entry* e : row) {
      const double len = extent_x(*e);
      on_ridge(r, *e, s + len / 2);
      s += len + 0.24;
    }
    const double len = extent_x(cs);
    if (s + 0.1 + len > r.length() - 0.2)
      throw UsageError(fmt::format("synth: the ridge ({:.1f} m) is too short for grade {}", r.length(), st.grade));
    on_ridge(r, cs, s + 0.1 + len / 2);
  }
  for (int ri : roof.gable_ridges) {
    const Ridge& r = roof.ridges[std::size_t(ri)];
    on_ridge(r, cs, 0.35 + extent_x(cs) / 2);
  }
  if (!roof.corners.empty()) {
    const Entry& ts = choose(lib, Category::tao_shou, Beast::none, nullptr, rt, pick);
    const auto [tlo, thi] = cache.get(ts).local_bounds();
    const double len = extent_x(ts), h = double(thi.z() - tlo.z());
    for (const Corner& c : roof.corners) {
      const double zc = c.p.z() - 0.15 - 0.5 * h;
      const double yaw = yaw_of(c.outward);
      const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Vector3d::UnitZ()).toRotationMatrix();
      add_box(scene, R, Vector3d(c.p.x(), c.p.y(), zc), Vector3d(-1.6, -0.11, -0.12), Vector3d(0.05, 0.11, 0.12));
      place(ts, yaw, Vector3d(c.p.x(), c.p.y(), zc - 0.5 * h) + c.outward * (0.5 * len), true, c.outward);
    }
  }
  if (st.tile_ends) {
    const Entry& gt = choose(lib, Category::other, Beast::none, "goutou", rt, pick);
    const auto [glo, ghi] = cache.get(gt).local_bounds();
    for (const Eave& e : roof.eaves) {
      const Vector3d m = 0.5 * (e.a + e.b);
      place(gt, yaw_of(e.outward), m + e.outward * (0.5 * extent_x(gt)) - Vector3d(0, 0, 0.6 * double(ghi.z() - glo.z())),
            true, e.outward);
    }
  }

  return comps;
}

struct SurveyResult {
  Cloud cloud;
  std::vector<std::pair<Vector3d, double>> fp_sites;  // where the simulated detector's false positives sit
};

// The survey: a UAV flight, ground views and close views of every component and of the false
// positives' sites, ray cast with Embree, noise added; full survey coordinates at `origin`.
SurveyResult survey_building(const SynthSettings& st, const Roof& roof, const SceneMesh& scene,
                             const std::vector<Placed>& comps, const Vector3d& origin, CounterRng& rng) {
  auto yaw_of = [](const Vector3d& v) { return std::atan2(v.y(), v.x()); };
  EmbreeScene embree(scene.mesh, st.id);
  std::vector<Ray> rays;
  std::uint64_t view_index = 0;
  // Rays from `eye` over a disc of `radius` around `target`, `spacing` apart at the target.
  auto view = [&](const Vector3d& eye, const Vector3d& target, double radius, double spacing) {
    CounterRng vr(st.seed, 0x1000000 + view_index++);
    const Vector3d f = target - eye;
    Vector3d u = f.cross(Vector3d::UnitZ());
    if (u.norm() < 1e-6) u = Vector3d::UnitX();
    u.normalize();
    const Vector3d v = u.cross(f.normalized());
    const int g = std::max(2, int(std::ceil(2 * radius / spacing)));
    for (int i = 0; i < g; ++i)
      for (int j = 0; j < g; ++j) {
        const double a = -radius + (i + vr.uniform()) * 2 * radius / g, b = -radius + (j + vr.uniform()) * 2 * radius / g;
        if (a * a + b * b > radius * radius) continue;
        Ray ray;
        ray.origin = eye.cast<float>();
        ray.direction = (f + a * u + b * v).cast<float>();
        ray.tnear = 0.05f;
        rays.push_back(ray);
      }
  };
  const Vector3d ext = roof.extent;
  const double radius_all = ext.head<2>().norm() + 1.0;
  for (int k = 0; k < 4; ++k) {  // UAV overview flight: four oblique passes
    const double az = kPi / 4 + k * kPi / 2;
    view(Vector3d(0.6 * ext.x() * std::cos(az) * 2, 0.6 * ext.y() * std::sin(az) * 2, ext.z() + 22),
         Vector3d(0, 0, 0.7 * ext.z()), radius_all, 0.16);
  }
  for (int k = 0; k < 4; ++k) {  // ground views
    const double az = k * kPi / 2;
    const Vector3d gd(std::cos(az), std::sin(az), 0);
    view(Vector3d(gd.x() * (ext.x() + 18), gd.y() * (ext.y() + 18), 1.6), Vector3d(0, 0, 0.6 * ext.z()),
         radius_all * 0.8, 0.22);
  }
  // Close views of every component (ridge flight lines and eave passes): density falls with range.
  auto close_views = [&](const Vector3d& centre, double size, bool eave, const Vector3d& outward) {
    const double spacing = std::clamp(size * st.point_spacing, 0.006, 0.04);
    const double radius = 0.6 * size + 0.15;
    const double az0 = yaw_of(outward);
    // Ridge components: flight lines on both sides of the ridge, looking across it (a view along
    // the ridge would see mostly the neighbours); eave components: passes outside the eave.
    const double azs[3] = {eave ? az0 - 1.0 : az0 + kPi / 2, eave ? az0 + 1.0 : az0 - kPi / 2, eave ? az0 : az0 + kPi / 2 + 0.6};
    const double els[3] = {eave ? 0.25 : 0.6, eave ? -0.2 : 0.6, eave ? 0.05 : 1.1};
    for (int k = 0; k < 3; ++k) {
      const double dist = 4.0 + 3.0 * rng.uniform();
      const Vector3d vd(std::cos(els[k]) * std::cos(azs[k]), std::cos(els[k]) * std::sin(azs[k]), std::sin(els[k]));
      view(centre + dist * vd, centre, radius, spacing);
    }
  };
  for (const Placed& p : comps) close_views(0.5 * (p.lo + p.hi), p.size, p.eave, p.outward);
  // False-positive sites: bare ridge stretches and slope centres, as a detector might flag them.
  SurveyResult out;
  std::vector<std::pair<Vector3d, double>>& fp_sites = out.fp_sites;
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
    const double size = 0.25 + 0.2 * rng.uniform();
    fp_sites.emplace_back(c, size);
    close_views(c, size, false, Vector3d::UnitX());
  }
  std::vector<RayHit> hits(rays.size());
  embree.intersect(rays, hits);
  Cloud& cloud = out.cloud;
  cloud.origin = origin;
  CounterRng noise(st.seed, 0xA015E);
  for (std::size_t i = 0; i < rays.size(); ++i) {
    if (!hits[i].hit) continue;
    const Eigen::Vector3f p = rays[i].origin + hits[i].t * rays[i].direction;
    const Eigen::Vector3d n(0.003 * noise.normal(), 0.003 * noise.normal(), 0.003 * noise.normal());
    cloud.points.push_back(p + n.cast<float>());
  }
  if (cloud.points.empty()) throw UsageError("synth: the virtual survey saw nothing");

  return out;
}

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

SynthReport synth_building(const Library& lib, const SynthSettings& st, const fs::path& dir) {
  if (roof_index(st.roof_type) == 0 && st.roof_type != "DH")
    throw UsageError(fmt::format("synth: '{}' is not a roof type (DH DG DP SH SA SP SO SG SF)", st.roof_type));
  {
    const RuleCheck rc = check_ridge_count(st.roof_type, st.grade);
    if (!rc.ok) throw UsageError(fmt::format("synth: grade {}: {}", st.grade, rc.reasons.front()));
  }
  // One random stream through every stage, in this order (the outputs depend on it).
  CounterRng rng(st.seed, 0x5E7A);
  const Roof roof = build_roof(st.roof_type, st.grade, rng);
  SceneMesh scene = roof_scene(roof);
  const std::uint64_t pick = rng.next_u64();
  const std::vector<Placed> comps = place_components(lib, st, roof, scene, rng, pick);
  const Vector3d origin = st.offset + Vector3d(st.position.x(), st.position.y(), 0);
  const SurveyResult survey = survey_building(st, roof, scene, comps, origin, rng);
  SimulatedDetector sim = simulate_detector(lib, st, comps, survey.fp_sites, origin, rng, pick);
  nlohmann::ordered_json& truth = sim.truth;
  const nlohmann::ordered_json& det = sim.detections;
  const Cloud& cloud = survey.cloud;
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
    photos = write_synth_photos(scene.mesh, pc, origin, roof.extent, ps, dir);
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
                                "detections = \"detections.json\"\ntruth = \"truth.json\"\n{}",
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
  for (int b = 0; b < n; ++b) {
    SynthSettings s = base;
    s.roof_type = types[std::size_t(order[std::size_t(b) % order.size()])].code;
    const int max_grade = default_grade(s.roof_type);
    s.grade = 1 + 2 * int(rng.below(std::uint64_t(max_grade / 2 + 1)));
    s.seed = mix64(seed * 1000003 + std::uint64_t(b));
    s.id = fmt::format("b{:03d}_{}", b + 1, s.roof_type);
    s.name = fmt::format("hall {} ({})", b + 1, types[std::size_t(order[std::size_t(b) % order.size()])].english);
    s.position = Vector2d(70.0 * (b % cols), 70.0 * (b / cols));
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
