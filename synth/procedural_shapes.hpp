// Closed procedural surfaces for the starter templates: superquadrics, swept tubes, lofted solids.
// Every part is a closed, consistently outward-oriented triangle surface; a template is a union
// (concatenation) of parts. Double precision while building; deterministic (no randomness here).
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "library/mesh.hpp"

namespace jishou::shapes {

using V2 = Eigen::Vector2d;
using V3 = Eigen::Vector3d;
using M3 = Eigen::Matrix3d;

struct Part {
  std::vector<V3> v;
  std::vector<std::array<std::uint32_t, 3>> f;

  void append(const Part& other);
  // Applies x -> R x + t (a mirroring R flips the faces so they stay outward).
  Part& transform(const M3& R, const V3& t);
  Part& translate(const V3& t) { return transform(M3::Identity(), t); }
  // Moves every vertex by `fn` (a smooth, orientation-preserving deformation).
  Part& deform(const std::function<V3(const V3&)>& fn);
};

M3 rot_x(double a);
M3 rot_y(double a);
M3 rot_z(double a);
// Rotation taking +x to `dir` (with `up` kept as close to +z as possible).
M3 frame_from_x(const V3& dir, const V3& up = V3::UnitZ());

// Superquadric about the origin: radii along x, y, z; exponents e_lat (profile in z), e_lon
// (section in xy): 1 = ellipsoid, < 1 boxy, > 1 pinched. Optional radial bumps r *= 1 + bump(lat, lon).
struct Superquadric {
  V3 radii{1, 1, 1};
  double e_lat = 1.0;
  double e_lon = 1.0;
  int n_lat = 16;  // rings from pole to pole
  int n_lon = 32;  // segments around
  std::function<double(double lat, double lon)> bump;  // lat in [-pi/2, pi/2], lon in [-pi, pi)
};
Part superquadric(const Superquadric& s);
Part ellipsoid(const V3& center, const V3& radii, int n_lat = 12, int n_lon = 24);

// A cross-section: closed polygon in the (n, b) plane, counter-clockwise, star-shaped about 0.
using Section = std::vector<V2>;
Section ellipse_section(int n);
Section superellipse_section(int n, double exponent);  // exponent < 1: rounded square
Section star_section(int n, int points, double depth); // ridged (flames, manes, scales)
Section d_section(int n);                               // half disc on a flat base (barrel tile)

// Sweeps `section` along `path` (>= 2 points) with per-station half-widths radius(s) = (along n,
// along b), s in [0, 1]; both ends capped. `up` fixes the initial normal n (transported along).
Part tube(const std::vector<V3>& path, const std::function<V2(double s)>& radius, const Section& section,
          const V3& up = V3::UnitZ());
// Straight tube (a solid of revolution about a->b when the section is round).
Part rod(const V3& a, const V3& b, double r0, double r1, int segments = 16, int stations = 6);

// Catmull-Rom curve through the control points, `n` samples (ends included).
std::vector<V3> curve(const std::vector<V3>& ctrl, int n);
// A planar spiral (e.g. a curled tail or a relief scroll) in the plane spanned by u, w.
std::vector<V3> spiral(const V3& center, const V3& u, const V3& w, double r0, double r1, double turns, int n);

// Collects parts into a mesh (float vertices, zero origin).
Mesh to_mesh(const Part& p);

}  // namespace jishou::shapes
