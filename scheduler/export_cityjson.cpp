#include "scheduler/export_cityjson.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <charconv>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <unordered_map>
#include <optional>
#include <vector>

#include "library/error.hpp"

namespace jishou {
namespace {

using nlohmann::ordered_json;

// Integer vertices count millimetres: the survey's precision and what every deliverable keeps.
constexpr double kScale = 0.001;
// Template vertices are real numbers in the template frame; rounded to micrometres so that float32
// noise does not print as 17 digits (a micrometre, times any fitted scale, is far below LoD tolerances).
constexpr double kTemplateStepsPerMetre = 1e6;
constexpr const char* kBodyLod = "2";      // the fitted roof body: roof shape, no ornament
constexpr const char* kTemplateLod = "3";  // ridge beasts are LoD3 detail
constexpr const char* kEpsgPrefix = "EPSG:";
constexpr const char* kCrsUrl = "https://www.opengis.net/def/crs/EPSG/0/";

using IVec = std::array<std::int64_t, 3>;
using RVec = std::array<double, 3>;

// A triangle with a repeated or collinear corner is no valid CityJSON ring (exact test on the
// stored coordinates, so that what is written is what is tested).
template <class V>
bool degenerate(const V& a, const V& b, const V& c) {
  if (a == b || b == c || a == c) return true;
  const double u[3] = {double(b[0] - a[0]), double(b[1] - a[1]), double(b[2] - a[2])};
  const double v[3] = {double(c[0] - a[0]), double(c[1] - a[1]), double(c[2] - a[2])};
  return u[1] * v[2] - u[2] * v[1] == 0 && u[2] * v[0] - u[0] * v[2] == 0 && u[0] * v[1] - u[1] * v[0] == 0;
}

// A surface of one ring: [[i, j, k]].
ordered_json triangle(std::size_t i, std::size_t j, std::size_t k) {
  return ordered_json::array({ordered_json::array({i, j, k})});
}

void check_finite(const Eigen::Vector3d& p, const std::string& where, const std::string& what) {
  if (!p.allFinite())
    throw DataError(where, fmt::format("{}: a non-finite coordinate ({}, {}, {})", what, p.x(), p.y(), p.z()));
}

// The document's "vertices": integer millimetres against `translate`, each distinct one stored once.
// A hash of three coordinates (integers or reals) for the vertex pools' look-ups.
struct TripleHash {
  template <class A> std::size_t operator()(const A& a) const {
    std::size_t h = 0;
    for (const auto& v : a) h = h * 1000003u ^ std::hash<std::decay_t<decltype(v)>>{}(v);
    return h;
  }
};

// "x,y,z" appended to `out`: integers, or (template vertices, on a micrometre grid) doubles in the
// shortest fixed-point text that reads back the same; std::to_chars, no format string to parse:
// the templates' numbers are most of a document.
void append_triple(std::string& out, const IVec& v) {
  char buf[24];
  for (std::size_t k = 0; k < 3; ++k) {
    if (k) out += ',';
    out.append(buf, std::size_t(std::to_chars(buf, buf + sizeof buf, v[k]).ptr - buf));
  }
}
void append_triple(std::string& out, const std::array<std::size_t, 3>& v) {
  append_triple(out, IVec{std::int64_t(v[0]), std::int64_t(v[1]), std::int64_t(v[2])});
}
void append_triple(std::string& out, const RVec& v) {
  char buf[512];  // the longest fixed text of a double (~310 digits) fits
  for (std::size_t k = 0; k < 3; ++k) {
    if (k) out += ',';
    out.append(buf, std::size_t(std::to_chars(buf, buf + sizeof buf, v[k], std::chars_format::fixed).ptr - buf));
  }
}

class VertexPool {
 public:
  explicit VertexPool(const Eigen::Vector3d& translate) : translate_(translate) {}
  IVec quantize(const Eigen::Vector3d& survey) const {
    IVec q;
    for (int k = 0; k < 3; ++k) q[std::size_t(k)] = std::llround((survey(k) - translate_(k)) / kScale);
    return q;
  }
  Eigen::Vector3d decode(const IVec& q) const {
    return {double(q[0]) * kScale + translate_.x(), double(q[1]) * kScale + translate_.y(),
            double(q[2]) * kScale + translate_.z()};
  }
  std::size_t add(const IVec& q) {
    const auto [it, fresh] = index_.emplace(q, list_.size());
    if (fresh) list_.push_back(q);
    return it->second;
  }
  // "[[x,y,z],…]" (written as text: a JSON tree of every vertex costs more than the rest).
  std::string text() const {
    std::string out = "[";
    for (std::size_t i = 0; i < list_.size(); ++i) {
      out += i ? ",[" : "[";
      append_triple(out, list_[i]);
      out += ']';
    }
    return out + "]";
  }

 private:
  Eigen::Vector3d translate_;
  std::vector<IVec> list_;
  std::unordered_map<IVec, std::size_t, TripleHash> index_;
};

bool same_mesh(const Mesh& a, const Mesh& b) {
  return &a == &b || (a.origin == b.origin && a.vertices == b.vertices && a.faces == b.faces);
}

// "geometry-templates": one MultiSurface per (code, mesh), shared "vertices-templates".
class TemplatePool {
 public:
  // Index of the template of `code` drawn from `mesh`; a code whose mesh differs between buildings
  // (two libraries in one complex) gets a template of its own rather than a wrong shape.
  std::size_t index(const std::string& code, const Mesh& mesh, const std::string& where) {
    for (std::size_t t = 0; t < recs_.size(); ++t)
      if (recs_[t].code == code && same_mesh(*recs_[t].mesh, mesh)) return t;
    return add(code, mesh, where);
  }
  // The corners of a template's surfaces (template frame, as written): for the extent.
  const std::vector<Eigen::Vector3d>& points(std::size_t t) const { return recs_[t].points; }
  bool empty() const { return recs_.empty(); }
  // The "geometry-templates" object as text (its triangles are most of the document).
  std::string text() const {
    std::string out = "{\"templates\":[";
    for (std::size_t t = 0; t < recs_.size(); ++t) {
      out += t ? ",{\"type\":\"MultiSurface\",\"lod\":\"" : "{\"type\":\"MultiSurface\",\"lod\":\"";
      out += kTemplateLod;
      out += "\",\"boundaries\":[";
      const auto& tris = recs_[t].triangles;
      for (std::size_t f = 0; f < tris.size(); ++f) {
        out += f ? ",[[" : "[[";
        append_triple(out, tris[f]);
        out += "]]";
      }
      out += "]}";
    }
    out += "],\"vertices-templates\":[";
    for (std::size_t i = 0; i < verts_.size(); ++i) {
      out += i ? ",[" : "[";
      append_triple(out, verts_[i]);
      out += ']';
    }
    return out + "]}";
  }

 private:
  struct Rec {
    std::string code;
    const Mesh* mesh;
    std::vector<std::array<std::size_t, 3>> triangles;  // one ring each, into verts_
    std::vector<Eigen::Vector3d> points;
  };
  static RVec rounded(const Eigen::Vector3d& p) {
    return {std::round(p.x() * kTemplateStepsPerMetre) / kTemplateStepsPerMetre,
            std::round(p.y() * kTemplateStepsPerMetre) / kTemplateStepsPerMetre,
            std::round(p.z() * kTemplateStepsPerMetre) / kTemplateStepsPerMetre};
  }
  std::size_t add_vertex(const RVec& v) {
    const auto [it, fresh] = vindex_.emplace(v, verts_.size());
    if (fresh) verts_.push_back(v);
    return it->second;
  }
  std::size_t add(const std::string& code, const Mesh& mesh, const std::string& where);

  std::vector<Rec> recs_;
  std::vector<RVec> verts_;
  std::unordered_map<RVec, std::size_t, TripleHash> vindex_;
};

std::size_t TemplatePool::add(const std::string& code, const Mesh& mesh, const std::string& where) {
  const std::string what = "template " + code;
  Rec rec{code, &mesh, {}, {}};
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    std::array<RVec, 3> c;
    for (std::size_t k = 0; k < 3; ++k) {
      const std::uint32_t i = mesh.faces[f][k];
      if (i >= mesh.vertices.size())
        throw DataError(where, fmt::format("{}: face {} names vertex {} of {}", what, f, i, mesh.vertices.size()));
      check_finite(mesh.vertex(i), where, what);
      c[k] = rounded(mesh.vertex(i));
    }
    if (degenerate(c[0], c[1], c[2])) continue;
    // One statement per corner: argument order is unspecified, the vertex order must not be.
    const std::size_t i0 = add_vertex(c[0]), i1 = add_vertex(c[1]), i2 = add_vertex(c[2]);
    rec.triangles.push_back({i0, i1, i2});
    for (const RVec& v : c) rec.points.emplace_back(v[0], v[1], v[2]);
  }
  if (rec.triangles.empty()) throw DataError(where, what + ": no triangle that is not degenerate (a MultiSurface needs one)");
  recs_.push_back(std::move(rec));
  return recs_.size() - 1;
}

// Axis-aligned box of everything drawn (real coordinates), widened to the millimetre grid.
struct Extent {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  void add(const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  bool empty() const { return !(lo.x() <= hi.x()); }
  ordered_json to_json() const {
    ordered_json out = ordered_json::array();
    for (int k = 0; k < 3; ++k) out.push_back(std::floor(lo(k) / kScale) * kScale);
    for (int k = 0; k < 3; ++k) out.push_back(std::ceil(hi(k) / kScale) * kScale);
    return out;
  }
};

struct Doc {
  explicit Doc(const Eigen::Vector3d& t) : translate(t), vertices(t) {}
  Eigen::Vector3d translate;
  VertexPool vertices;
  TemplatePool templates;
  Extent extent;
  ordered_json objects = ordered_json::object();
};

void insert_object(Doc& d, const std::string& id, ordered_json object, const std::string& where) {
  if (d.objects.contains(id))
    throw DataError(where, fmt::format("two city objects with the id '{}' (building and detection ids must be unique)", id));
  d.objects[id] = std::move(object);
}

// "EPSG:<n>" → the OGC URL CityJSON asks for; "" for no crs.
std::string crs_url(const std::string& crs, const std::string& where) {
  if (crs.empty()) return {};
  const std::string prefix = kEpsgPrefix;
  const std::string code = crs.substr(std::min(prefix.size(), crs.size()));
  const bool digits = !code.empty() && code.find_first_not_of("0123456789") == std::string::npos;
  if (crs.rfind(prefix, 0) != 0 || !digits) throw DataError(where, fmt::format("crs '{}' is not EPSG:<number>", crs));
  return kCrsUrl + code;
}



ordered_json building_attributes(const ExportBuilding& b) {
  std::size_t counts[3] = {0, 0, 0};
  for (const ComponentOutcome& c : b.components) ++counts[std::size_t(c.status)];
  ordered_json a;
  a["name"] = b.name;
  a["roof_type"] = b.roof_type;
  if (b.grade >= 0) a["grade"] = b.grade;
  if (!b.roof_form.empty()) a["roof_form"] = b.roof_form;
  a["components"] = {{to_string(ComponentStatus::placed), counts[std::size_t(ComponentStatus::placed)]},
                     {to_string(ComponentStatus::rejected), counts[std::size_t(ComponentStatus::rejected)]},
                     {to_string(ComponentStatus::skipped), counts[std::size_t(ComponentStatus::skipped)]}};
  a["survey_offset"] = {b.offset.x(), b.offset.y(), b.offset.z()};
  // Placed rows without a pose cannot be drawn: say which, so that a count that differs is explained.
  if (const auto missing = missing_pose(b); !missing.empty()) {
    ordered_json ids = ordered_json::array();
    for (std::size_t i : missing) ids.push_back(b.components[i].detection);
    a["placed_without_pose"] = ids;
  }
  return a;
}

// The fitted roof as one LoD2 MultiSurface of RoofSurface triangles; nullopt without a body (or
// when every triangle is degenerate at millimetre precision).
std::optional<ordered_json> body_geometry(Doc& d, const ExportBuilding& b) {
  if (!b.roof_body) return std::nullopt;
  const Mesh& m = *b.roof_body;
  ordered_json boundaries = ordered_json::array(), values = ordered_json::array();
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    std::array<IVec, 3> q;
    for (std::size_t k = 0; k < 3; ++k) {
      const std::uint32_t i = m.faces[f][k];
      if (i >= m.vertices.size())
        throw DataError(b.id, fmt::format("roof body: face {} names vertex {} of {}", f, i, m.vertices.size()));
      check_finite(m.vertex(i), b.id, "roof body");
      q[k] = d.vertices.quantize(m.vertex(i));
    }
    if (degenerate(q[0], q[1], q[2])) continue;
    const std::size_t i0 = d.vertices.add(q[0]), i1 = d.vertices.add(q[1]), i2 = d.vertices.add(q[2]);
    boundaries.push_back(triangle(i0, i1, i2));
    values.push_back(0);
    for (const IVec& v : q) d.extent.add(d.vertices.decode(v));
  }
  if (boundaries.empty()) return std::nullopt;
  const ordered_json roof = ordered_json::object({{"type", "RoofSurface"}});
  ordered_json semantics = {{"surfaces", ordered_json::array({roof})}, {"values", values}};
  return ordered_json{{"type", "MultiSurface"}, {"lod", kBodyLod}, {"boundaries", boundaries}, {"semantics", semantics}};
}

// A placed component as a GeometryInstance. CityJSON (after CityGML's ImplicitGeometry) maps a
// template vertex v to  M·v + reference point;  so the reference point carries T's translation (a
// millimetre vertex like every other) and M is T's linear part (rotation × per-axis scale) with a
// zero translation: together T·v within the half-millimetre rounding of the reference point.
ordered_json installation(Doc& d, const ExportBuilding& b, const ComponentOutcome& c, std::size_t tpl) {
  const Eigen::Matrix3d A = c.T.topLeftCorner<3, 3>();
  // T is template → survey already: its translation is the survey point (local + offset).
  const Eigen::Vector3d t = c.T.topRightCorner<3, 1>();
  check_finite(t, b.id, "component " + c.detection);
  if (!A.allFinite()) throw DataError(b.id, fmt::format("component {}: a non-finite transform", c.detection));
  const IVec q = d.vertices.quantize(t);
  const Eigen::Vector3d ref = d.vertices.decode(q);
  for (const Eigen::Vector3d& p : d.templates.points(tpl)) d.extent.add(ref + A * p);
  ordered_json matrix = ordered_json::array();  // row-major, as the spec orders it
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) matrix.push_back(r < 3 && k < 3 ? A(r, k) : (r == 3 && k == 3 ? 1.0 : 0.0));
  ordered_json g = {{"type", "GeometryInstance"}, {"template", tpl},
                    {"boundaries", ordered_json::array({d.vertices.add(q)})}, {"transformationMatrix", matrix}};
  ordered_json o;
  o["type"] = "BuildingInstallation";
  o["parents"] = ordered_json::array({b.id});
  // Every component of a pose has numbers, so no null attribute appears (the spec would allow one).
  o["attributes"] = component_attributes(b, c);
  o["geometry"] = ordered_json::array({g});
  return o;
}

// One building's city objects: the Building, then an installation per placed, posed component in
// detection order. Rejected and skipped components are no city objects (placements.csv and the
// report list them); ridges neither (a Building's geometry holds no lines; other deliverables do).
void add_building(Doc& d, const ExportBuilding& b) {
  const std::vector<std::string> codes = instanced_codes(b);
  if (!codes.empty() && !b.mesh) throw DataError(b.id, "CityJSON: placed components but no template meshes");
  std::map<std::string, std::size_t> tpl;
  for (const std::string& code : codes) tpl[code] = d.templates.index(code, b.mesh(code), b.id);
  std::optional<ordered_json> body = body_geometry(d, b);  // first: the body's vertices lead the list
  ordered_json children = ordered_json::array();
  std::vector<std::pair<std::string, ordered_json>> parts;
  for (std::size_t i : placed_instances(b)) {
    const ComponentOutcome& c = b.components[i];
    parts.emplace_back(b.id + "-" + c.detection, installation(d, b, c, tpl.at(c.code)));
    children.push_back(parts.back().first);
  }
  ordered_json building;
  building["type"] = "Building";
  building["attributes"] = building_attributes(b);
  if (!children.empty()) building["children"] = children;
  building["geometry"] = ordered_json::array();
  if (body) building["geometry"].push_back(std::move(*body));
  insert_object(d, b.id, std::move(building), b.id);
  for (auto& [id, o] : parts) insert_object(d, id, std::move(o), b.id);
}

// The document as text: the tree for the small parts, the vertices and the templates (most of
// the bytes) written directly in their places.
std::string document(Doc& d, const std::string& title, const std::string& crs) {
  static const std::string kVertices = "\x01vertices", kTemplates = "\x01templates";  // placeholders no text holds
  ordered_json j;
  j["type"] = "CityJSON";
  j["version"] = "2.0";
  j["transform"] = {{"scale", {kScale, kScale, kScale}},
                    {"translate", {d.translate.x(), d.translate.y(), d.translate.z()}}};
  ordered_json meta;
  if (!crs.empty()) meta["referenceSystem"] = crs;
  meta["title"] = title;
  if (!d.extent.empty()) meta["geographicalExtent"] = d.extent.to_json();
  j["metadata"] = meta;
  j["CityObjects"] = std::move(d.objects);
  j["vertices"] = kVertices;
  if (!d.templates.empty()) j["geometry-templates"] = kTemplates;
  std::string out = j.dump();
  auto splice = [&](const std::string& key, const std::string& text) {
    const std::string quoted = ordered_json(key).dump();  // as dump() wrote it: "\u0001…"
    const std::size_t at = out.rfind(quoted);
    if (at != std::string::npos) out.replace(at, quoted.size(), text);
  };
  if (!d.templates.empty()) splice(kTemplates, d.templates.text());
  splice(kVertices, d.vertices.text());
  return out;
}

// The one crs of all buildings ("" for none); DataError listing the buildings of each crs otherwise.
std::string common_crs(std::span<const ExportBuilding> buildings, const std::string& complex_name) {
  std::vector<std::pair<std::string, std::vector<std::string>>> groups;  // in order of first use
  for (const ExportBuilding& b : buildings) {
    auto it = std::find_if(groups.begin(), groups.end(), [&](const auto& g) { return g.first == b.crs; });
    if (it == groups.end()) it = groups.insert(groups.end(), {b.crs, {}});
    it->second.push_back(b.id);
  }
  if (groups.size() <= 1) return groups.empty() ? std::string() : groups[0].first;
  std::string list;
  for (const auto& [crs, ids] : groups)
    list += fmt::format("{}{} ({})", list.empty() ? "" : "; ", crs.empty() ? "none" : crs, fmt::join(ids, ", "));
  throw DataError(complex_name, "CityJSON: one file needs one crs, the buildings differ: " + list);
}

}  // namespace

std::string cityjson_building_text(const ExportBuilding& b) {
  const std::string crs = crs_url(b.crs, b.id);
  Doc d(b.offset);
  add_building(d, b);
  return document(d, b.name, crs);
}

nlohmann::ordered_json cityjson_building(const ExportBuilding& b) { return ordered_json::parse(cityjson_building_text(b)); }

nlohmann::ordered_json cityjson_complex(std::span<const ExportBuilding> buildings, const std::string& complex_name) {
  const std::string crs = crs_url(common_crs(buildings, complex_name), complex_name);
  Doc d(buildings.empty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(buildings.front().offset));
  for (const ExportBuilding& b : buildings) add_building(d, b);
  return ordered_json::parse(document(d, complex_name, crs));
}

}  // namespace jishou
