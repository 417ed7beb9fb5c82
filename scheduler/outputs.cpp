#include "scheduler/outputs.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <limits>
#include <cmath>
#include <cstring>
#include <map>

#include "engine/embree_scene.hpp"
#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "scheduler/point_clusters.hpp"

namespace jishou {
namespace fs = std::filesystem;
using Eigen::Vector3d;

namespace {

Vector3d apply(const Eigen::Matrix4d& T, const Vector3d& v) {
  return T.topLeftCorner<3, 3>() * v + T.topRightCorner<3, 1>();
}

}  // namespace

int lod_reached(double rms) {
  int best = 0;
  for (const auto& l : lod_tolerance_table())
    if (rms <= l.tolerance_m) best = std::max(best, l.lod);
  return best;
}

namespace {
constexpr double kRowLinkFactor = 2.5;  // zou shou closer than this × the median neighbour distance share a row …
constexpr double kRowLinkMinM = 0.8;    // … and at least this close (m)

// The placed zou shou in rows, one per ridge: single-linkage clusters in 3D (the upper and the
// lower eave's rows of a double-eave roof lie apart in height), named by their plan azimuth from
// the centre and their height.
std::map<std::string, std::vector<std::pair<double, Beast>>> beast_rows(const Library& lib, const std::vector<ComponentOutcome>& comps,
                                                                       const Vector3d& centre) {
  std::vector<Vector3d> at;
  std::vector<Beast> beast;
  for (const auto& c : comps) {
    if (c.status != ComponentStatus::placed) continue;
    const Entry* e = lib.find(c.code);
    if (!e || e->category != Category::zou_shou) continue;
    at.push_back(c.T.topRightCorner<3, 1>() - centre);
    beast.push_back(e->beast);
  }
  const std::size_t n = at.size();
  const double link = n > 1 ? std::max(kRowLinkMinM, kRowLinkFactor * median_neighbour_distance(at)) : kRowLinkMinM;
  int rows = 0;
  const std::vector<int> row = link_clusters(at, link, &rows);
  std::map<std::string, std::vector<std::pair<double, Beast>>> out;
  for (int r = 0; r < rows; ++r) {
    Vector3d mean = Vector3d::Zero();
    int k = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (row[i] == r) mean += at[i], ++k;
    mean /= double(k);
    const double az = std::fmod(std::atan2(mean.y(), mean.x()) * 180 / M_PI + 360, 360);
    const std::string name = fmt::format("azimuth {:03.0f}° height {:+.1f} m", az, mean.z());
    for (std::size_t i = 0; i < n; ++i)
      if (row[i] == r) out[name].push_back({at[i].head<2>().norm(), beast[i]});
  }
  return out;
}
}  // namespace

// The ridge-row rule over each row of placed zou shou (beast_rows), outer end first.
nlohmann::ordered_json ridge_check(const BuildingInput& b, const Library& lib, const std::vector<ComponentOutcome>& comps,
                                   const Vector3d& centre) {
  auto ridges = beast_rows(lib, comps, centre);
  nlohmann::ordered_json out;
  out["rule"] = "immortal first, then the row order; odd count ≤ 9 behind the immortal (10 only on DH)";
  out["grade"] = b.grade;
  out["ridges"] = nlohmann::json::array();
  nlohmann::json anomalies = nlohmann::json::array();
  for (auto& [q, items] : ridges) {
    std::sort(items.begin(), items.end(), [](const auto& x, const auto& y) { return x.first > y.first; });
    std::vector<Beast> row;
    nlohmann::json names = nlohmann::json::array();
    for (const auto& it : items) {
      row.push_back(it.second);
      names.push_back(std::string(to_string(it.second)));
    }
    RuleCheck rc = check_ridge_row(b.roof_type, row);
    const int behind = int(row.size()) - (!row.empty() && row[0] == Beast::immortal ? 1 : 0);
    if (b.grade >= 0 && behind != b.grade) {
      rc.ok = false;
      rc.reasons.push_back(fmt::format("{} beasts behind the immortal, building.toml grade says {}", behind, b.grade));
    }
    for (const auto& r : rc.reasons) anomalies.push_back(fmt::format("ridge {}: {}", q, r));
    out["ridges"].push_back({{"ridge", q}, {"beasts", names}, {"ok", rc.ok}, {"reasons", rc.reasons}});
  }
  out["anomalies"] = anomalies;
  out["ok"] = anomalies.empty();
  return out;
}


// ---- GLB -----------------------------------------------------------------------------------------

std::string roof_glb_bytes(const std::string& building_id, const std::vector<ComponentOutcome>& comps,
                           const MeshLookup& mesh, const Vector3d& offset, const Mesh* roof_body) {
  std::vector<std::string> codes;
  for (const auto& c : comps)
    if (c.status == ComponentStatus::placed && std::find(codes.begin(), codes.end(), c.code) == codes.end()) codes.push_back(c.code);
  std::sort(codes.begin(), codes.end());
  std::string bin;
  nlohmann::ordered_json g;
  g["asset"] = {{"version", "2.0"}, {"generator", "jishou run"}};
  g["scene"] = 0;
  g["scenes"] = nlohmann::json::array({{{"name", building_id}, {"nodes", {0}}}});
  nlohmann::json meshes = nlohmann::json::array(), accessors = nlohmann::json::array(), views = nlohmann::json::array();
  auto pad4 = [&] {
    while (bin.size() % 4) bin.push_back('\0');
  };
  auto add_mesh = [&](const Mesh& m, const std::string& name, int material, const Vector3d& shift) {
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
    const std::size_t pos_off = bin.size();
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
      const Eigen::Vector3f v = (m.vertex(i) - shift).cast<float>();  // small coordinates
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
      bin.append(reinterpret_cast<const char*>(v.data()), 12);
    }
    const std::size_t pos_len = bin.size() - pos_off;
    pad4();
    const std::size_t idx_off = bin.size();
    for (const auto& f : m.faces) bin.append(reinterpret_cast<const char*>(f.data()), 12);
    const std::size_t idx_len = bin.size() - idx_off;
    const int view0 = int(views.size()), acc0 = int(accessors.size());
    views.push_back({{"buffer", 0}, {"byteOffset", pos_off}, {"byteLength", pos_len}, {"target", 34962}});
    views.push_back({{"buffer", 0}, {"byteOffset", idx_off}, {"byteLength", idx_len}, {"target", 34963}});
    accessors.push_back({{"bufferView", view0}, {"componentType", 5126}, {"count", m.vertices.size()}, {"type", "VEC3"},
                         {"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}});
    accessors.push_back(
        {{"bufferView", view0 + 1}, {"componentType", 5125}, {"count", 3 * m.faces.size()}, {"type", "SCALAR"}});
    meshes.push_back({{"name", name},
                      {"primitives", {{{"attributes", {{"POSITION", acc0}}}, {"indices", acc0 + 1}, {"mode", 4}, {"material", material}}}}});
  };
  for (const auto& code : codes) add_mesh(mesh(code), code, 0, Vector3d::Zero());  // template frame
  // The fitted roof body, in the root's local frame (survey − offset).
  const bool body = roof_body && !roof_body->faces.empty();
  if (body) add_mesh(*roof_body, "roof", 1, offset);
  nlohmann::json nodes = nlohmann::json::array();
  nlohmann::json children = nlohmann::json::array();
  nlohmann::json root = {{"name", building_id},
                         {"translation", {offset.x(), offset.y(), offset.z()}},
                         {"extras", {{"survey_offset", {offset.x(), offset.y(), offset.z()}},
                                     {"frame", "children are in a local frame; add survey_offset for survey coordinates"}}}};
  nodes.push_back(root);
  for (const auto& c : comps) {
    if (c.status != ComponentStatus::placed) continue;
    const int mi = int(std::find(codes.begin(), codes.end(), c.code) - codes.begin());
    Eigen::Matrix4d L = c.T;
    L.topRightCorner<3, 1>() -= offset;
    nlohmann::json mat = nlohmann::json::array();
    for (int col = 0; col < 4; ++col)
      for (int r = 0; r < 4; ++r) mat.push_back(L(r, col));  // glTF: column-major
    children.push_back(int(nodes.size()));
    nodes.push_back({{"name", fmt::format("{} {}", c.detection, c.code)},
                     {"mesh", mi},
                     {"matrix", mat},
                     {"extras", {{"detection", c.detection}, {"code", c.code}, {"class", c.cls}, {"rms_m", c.rms_m}}}});
  }
  if (body) {
    children.push_back(int(nodes.size()));
    nodes.push_back({{"name", "roof"}, {"mesh", int(meshes.size()) - 1}, {"extras", {{"kind", "fitted roof body"}}}});
  }
  if (!children.empty()) nodes[0]["children"] = children;
  g["nodes"] = nodes;
  if (!meshes.empty()) {
    g["meshes"] = meshes;
    g["accessors"] = accessors;
    g["bufferViews"] = views;
    g["buffers"] = nlohmann::json::array({{{"byteLength", bin.size()}}});
    g["materials"] = nlohmann::json::array(
        {{{"name", "placed"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.35, 0.75, 0.35, 1.0}}, {"metallicFactor", 0.0}}}},
         {{"name", "roof"},
          {"doubleSided", true},
          {"pbrMetallicRoughness", {{"baseColorFactor", {0.62, 0.38, 0.26, 1.0}}, {"metallicFactor", 0.0}}}}});
  }
  std::string json = g.dump();
  while (json.size() % 4) json.push_back(' ');
  pad4();
  std::string out;
  auto u32 = [&](std::uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
  const std::uint32_t total = 12 + 8 + std::uint32_t(json.size()) + (bin.empty() ? 0 : 8 + std::uint32_t(bin.size()));
  u32(0x46546C67);  // "glTF"
  u32(2);
  u32(total);
  u32(std::uint32_t(json.size()));
  u32(0x4E4F534A);  // "JSON"
  out += json;
  if (!bin.empty()) {
    u32(std::uint32_t(bin.size()));
    u32(0x004E4942);  // "BIN\0"
    out += bin;
  }
  return out;
}

// ---- preview -------------------------------------------------------------------------------------

std::vector<unsigned char> render_preview(const Cloud& scan, const std::vector<ComponentOutcome>& comps,
                                          const MeshLookup& mesh, int W, int H) {
  std::vector<unsigned char> rgb(std::size_t(W) * std::size_t(H) * 3, 255);
  if (scan.empty()) return rgb;
  const auto [blo, bhi] = scan.bounds();
  const Vector3d centre = 0.5 * (blo + bhi);
  const double az = -60.0 * M_PI / 180, el = 40.0 * M_PI / 180;
  const Vector3d f = -Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));  // view dir
  const Vector3d r = f.cross(Vector3d::UnitZ()).normalized(), u = r.cross(f);
  // Fit the bounding box into the image.
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  for (int i = 0; i < 8; ++i) {
    const Vector3d c((i & 1) ? bhi.x() : blo.x(), (i & 2) ? bhi.y() : blo.y(), (i & 4) ? bhi.z() : blo.z());
    const Vector3d d = c - centre;
    xmin = std::min(xmin, d.dot(r)), xmax = std::max(xmax, d.dot(r));
    ymin = std::min(ymin, d.dot(u)), ymax = std::max(ymax, d.dot(u));
  }
  const double px = 1.04 * std::max((xmax - xmin) / W, (ymax - ymin) / H);  // metres per pixel
  const double cx = 0.5 * (xmin + xmax), cy = 0.5 * (ymin + ymax);
  std::vector<float> depth(std::size_t(W) * H, std::numeric_limits<float>::infinity());
  std::vector<float> shade(std::size_t(W) * H, 0);
  const double zrange = std::max(1e-6, bhi.z() - blo.z());
  const std::size_t step = std::max<std::size_t>(1, scan.size() / 400000);
  for (std::size_t i = 0; i < scan.size(); i += step) {
    const Vector3d d = (scan.origin - centre) + scan.points[i].cast<double>();
    const int x = int(std::floor((d.dot(r) - cx) / px + W / 2.0)), y = int(std::floor(H / 2.0 - (d.dot(u) - cy) / px));
    if (x < 0 || y < 0 || x >= W || y >= H) continue;
    const float z = float(d.dot(f));
    const std::size_t k = std::size_t(y) * W + std::size_t(x);
    if (z < depth[k]) depth[k] = z, shade[k] = float(0.35 + 0.5 * ((d.z() + centre.z() - blo.z()) / zrange));
  }
  // Fitted templates, in the frame centred on `centre`.
  Mesh scene;
  std::vector<int> face_status;  // 0 placed, 1 rejected
  for (const auto& c : comps) {
    if (!c.has_pose) continue;
    const Mesh& m = mesh(c.code);
    const auto base = std::uint32_t(scene.vertices.size());
    Eigen::Matrix4d T = c.T;
    T.topRightCorner<3, 1>() -= centre;
    for (std::size_t i = 0; i < m.vertices.size(); ++i) scene.vertices.push_back(apply(T, m.vertex(i)).cast<float>());
    for (const auto& fc : m.faces) {
      scene.faces.push_back({base + fc[0], base + fc[1], base + fc[2]});
      face_status.push_back(c.status == ComponentStatus::placed ? 0 : 1);
    }
  }
  std::vector<RayHit> hits;
  if (!scene.faces.empty()) {
    EmbreeScene es(scene, "preview");
    std::vector<Ray> rays(std::size_t(W) * H);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        Ray& ray = rays[std::size_t(y) * W + std::size_t(x)];
        const double sx = (x + 0.5 - W / 2.0) * px + cx, sy = (H / 2.0 - y - 0.5) * px + cy;
        ray.origin = (r * sx + u * sy - f * 1000.0).cast<float>();
        ray.direction = f.cast<float>();
      }
    hits.resize(rays.size());
    es.intersect(rays, hits);
  }
  const Vector3d light = Vector3d(0.3, -0.5, 0.8).normalized();
  for (std::size_t k = 0; k < depth.size(); ++k) {
    unsigned char* p = &rgb[3 * k];
    if (!hits.empty() && hits[k].hit && double(hits[k].t) - 1000.0 <= double(depth[k]) + 0.03) {
      const double lit = 0.3 + 0.7 * std::abs(hits[k].normal.cast<double>().dot(light));
      const double col[2][3] = {{0.25, 0.85, 0.3}, {0.95, 0.25, 0.2}};
      const int s = face_status[hits[k].primitive];
      for (int c = 0; c < 3; ++c) p[c] = (unsigned char)std::clamp(255.0 * lit * col[s][c], 0.0, 255.0);
    } else if (std::isfinite(depth[k])) {
      const auto g = (unsigned char)std::clamp(255.0 * shade[k], 0.0, 255.0);
      p[0] = p[1] = p[2] = g;
    }
  }
  return rgb;
}


}  // namespace jishou
