#include "synth/procedural_shapes.hpp"

#include <cmath>
#include <numbers>

namespace jishou::shapes {
namespace {
constexpr double kPi = std::numbers::pi;

double sgnpow(double c, double e) {
  const double a = std::pow(std::abs(c), e);
  return c < 0 ? -a : a;
}

V3 any_perpendicular(const V3& t) {
  const V3 a = std::abs(t.z()) < 0.9 ? V3::UnitZ() : V3::UnitX();
  return (a - a.dot(t) * t).normalized();
}
}  // namespace

void Part::append(const Part& other) {
  const auto base = std::uint32_t(v.size());
  v.insert(v.end(), other.v.begin(), other.v.end());
  f.reserve(f.size() + other.f.size());
  for (const auto& t : other.f) f.push_back({t[0] + base, t[1] + base, t[2] + base});
}

Part& Part::transform(const M3& R, const V3& t) {
  for (auto& p : v) p = R * p + t;
  if (R.determinant() < 0)
    for (auto& tri : f) std::swap(tri[1], tri[2]);
  return *this;
}

Part& Part::deform(const std::function<V3(const V3&)>& fn) {
  for (auto& p : v) p = fn(p);
  return *this;
}

M3 rot_x(double a) { return Eigen::AngleAxisd(a, V3::UnitX()).toRotationMatrix(); }
M3 rot_y(double a) { return Eigen::AngleAxisd(a, V3::UnitY()).toRotationMatrix(); }
M3 rot_z(double a) { return Eigen::AngleAxisd(a, V3::UnitZ()).toRotationMatrix(); }

M3 frame_from_x(const V3& dir, const V3& up) {
  const V3 x = dir.normalized();
  V3 y = up.cross(x);
  if (y.norm() < 1e-9) y = any_perpendicular(x).cross(x);
  y.normalize();
  const V3 z = x.cross(y);
  M3 R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return R;
}

Part superquadric(const Superquadric& s) {
  Part p;
  const int nl = std::max(s.n_lat, 3), nu = std::max(s.n_lon, 3);
  auto point = [&](double lat, double lon) {
    const double cl = std::cos(lat), sl = std::sin(lat);
    V3 q(s.radii.x() * sgnpow(cl, s.e_lat) * sgnpow(std::cos(lon), s.e_lon),
         s.radii.y() * sgnpow(cl, s.e_lat) * sgnpow(std::sin(lon), s.e_lon), s.radii.z() * sgnpow(sl, s.e_lat));
    if (s.bump) q *= 1.0 + s.bump(lat, lon);
    return q;
  };
  p.v.push_back(point(-kPi / 2, 0));  // south pole
  for (int k = 1; k < nl; ++k) {
    const double lat = -kPi / 2 + kPi * k / nl;
    for (int j = 0; j < nu; ++j) p.v.push_back(point(lat, -kPi + 2 * kPi * j / nu));
  }
  p.v.push_back(point(kPi / 2, 0));  // north pole
  const auto S = 0u, N = std::uint32_t(p.v.size() - 1);
  auto ring = [&](int k, int j) { return std::uint32_t(1 + (k - 1) * nu + ((j % nu) + nu) % nu); };
  for (int j = 0; j < nu; ++j) p.f.push_back({S, ring(1, j + 1), ring(1, j)});
  for (int k = 1; k < nl - 1; ++k)
    for (int j = 0; j < nu; ++j) {
      const auto a = ring(k, j), b = ring(k, j + 1), c = ring(k + 1, j + 1), d = ring(k + 1, j);
      p.f.push_back({a, b, c});
      p.f.push_back({a, c, d});
    }
  for (int j = 0; j < nu; ++j) p.f.push_back({ring(nl - 1, j), ring(nl - 1, j + 1), N});
  return p;
}

Part ellipsoid(const V3& center, const V3& radii, int n_lat, int n_lon) {
  Superquadric s;
  s.radii = radii;
  s.n_lat = n_lat;
  s.n_lon = n_lon;
  return superquadric(s).translate(center);
}

Section ellipse_section(int n) {
  Section s;
  for (int i = 0; i < n; ++i) s.emplace_back(std::cos(2 * kPi * i / n), std::sin(2 * kPi * i / n));
  return s;
}

Section superellipse_section(int n, double e) {
  Section s;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * kPi * i / n;
    s.emplace_back(sgnpow(std::cos(a), e), sgnpow(std::sin(a), e));
  }
  return s;
}

Section star_section(int n, int points, double depth) {
  Section s;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * kPi * i / n;
    const double r = 1.0 - depth * 0.5 * (1 - std::cos(points * a));
    s.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  return s;
}

Section d_section(int n) {
  // Upper half disc (radius 1, centre (0, -0.35)) and its flat base, sampled evenly.
  Section s;
  const int arc = (n * 3) / 4, flat = n - arc;
  for (int i = 0; i < arc; ++i) {
    const double a = kPi * i / arc;
    s.emplace_back(std::cos(a), std::sin(a) - 0.35);
  }
  for (int i = 0; i < flat; ++i) s.emplace_back(-1.0 + 2.0 * i / flat, -0.35);
  return s;
}

Part tube(const std::vector<V3>& path, const std::function<V2(double)>& radius, const Section& section,
          const V3& up) {
  Part p;
  const int n = int(path.size()), m = int(section.size());
  if (n < 2 || m < 3) return p;
  std::vector<V3> tangents(n);
  for (int i = 0; i < n; ++i) {
    const V3 d = path[std::min(i + 1, n - 1)] - path[std::max(i - 1, 0)];
    tangents[i] = d.norm() > 1e-12 ? d.normalized() : (i > 0 ? tangents[i - 1] : V3::UnitX());
  }
  V3 nrm = up - up.dot(tangents[0]) * tangents[0];
  nrm = nrm.norm() > 1e-9 ? nrm.normalized() : any_perpendicular(tangents[0]);
  for (int i = 0; i < n; ++i) {
    if (i > 0) {  // parallel transport: rotate the normal with the tangent
      const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(tangents[i - 1], tangents[i]);
      nrm = q * nrm;
      nrm = (nrm - nrm.dot(tangents[i]) * tangents[i]).normalized();
    }
    const V3 bin = tangents[i].cross(nrm);
    const V2 r = radius(n > 1 ? double(i) / (n - 1) : 0.0);
    for (const auto& c : section) p.v.push_back(path[i] + r.x() * c.x() * nrm + r.y() * c.y() * bin);
  }
  const auto c0 = std::uint32_t(p.v.size());
  p.v.push_back(path.front());
  const auto c1 = std::uint32_t(p.v.size());
  p.v.push_back(path.back());
  auto at = [&](int i, int j) { return std::uint32_t(i * m + (j % m)); };
  for (int i = 0; i + 1 < n; ++i)
    for (int j = 0; j < m; ++j) {
      p.f.push_back({at(i, j), at(i, j + 1), at(i + 1, j + 1)});
      p.f.push_back({at(i, j), at(i + 1, j + 1), at(i + 1, j)});
    }
  for (int j = 0; j < m; ++j) {
    p.f.push_back({c0, at(0, j + 1), at(0, j)});
    p.f.push_back({c1, at(n - 1, j), at(n - 1, j + 1)});
  }
  return p;
}

Part rod(const V3& a, const V3& b, double r0, double r1, int segments, int stations) {
  std::vector<V3> path;
  for (int i = 0; i < stations; ++i) path.push_back(a + (b - a) * (double(i) / (stations - 1)));
  return tube(path, [&](double s) { const double r = r0 + (r1 - r0) * s; return V2(r, r); },
              ellipse_section(segments), any_perpendicular((b - a).normalized()));
}

std::vector<V3> curve(const std::vector<V3>& ctrl, int n) {
  std::vector<V3> out;
  const int k = int(ctrl.size());
  if (k == 0) return out;
  if (k == 1) return std::vector<V3>(std::max(n, 1), ctrl[0]);
  for (int i = 0; i < n; ++i) {
    const double t = double(i) / (n - 1) * (k - 1);
    const int seg = std::min(int(t), k - 2);
    const double u = t - seg;
    const V3& p1 = ctrl[seg];
    const V3& p2 = ctrl[seg + 1];
    const V3 p0 = seg > 0 ? ctrl[seg - 1] : 2 * p1 - p2;
    const V3 p3 = seg + 2 < k ? ctrl[seg + 2] : 2 * p2 - p1;
    const double u2 = u * u, u3 = u2 * u;
    out.push_back(0.5 * ((2 * p1) + (-p0 + p2) * u + (2 * p0 - 5 * p1 + 4 * p2 - p3) * u2 +
                         (-p0 + 3 * p1 - 3 * p2 + p3) * u3));
  }
  return out;
}

std::vector<V3> spiral(const V3& center, const V3& u, const V3& w, double r0, double r1, double turns, int n) {
  std::vector<V3> out;
  for (int i = 0; i < n; ++i) {
    const double t = double(i) / (n - 1);
    const double a = 2 * kPi * turns * t;
    const double r = r0 + (r1 - r0) * t;
    out.push_back(center + r * (std::cos(a) * u + std::sin(a) * w));
  }
  return out;
}

Mesh to_mesh(const Part& p) {
  Mesh m;
  m.vertices.reserve(p.v.size());
  for (const auto& q : p.v) m.vertices.push_back(q.cast<float>());
  m.faces = p.f;
  return m;
}

}  // namespace jishou::shapes
