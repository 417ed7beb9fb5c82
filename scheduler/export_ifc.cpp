#include "scheduler/export_ifc.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <vector>

#include "library/error.hpp"

namespace jishou {
using Eigen::Matrix3d;
using Eigen::Matrix4d;
using Eigen::Vector3d;

namespace {

// Precision of the Model context (m): well below the millimetre the survey keeps.
constexpr double kContextPrecision = 1e-5;
// Fixed-point text longer than this switches to exponent form (keeps huge/tiny reals short).
constexpr std::size_t kMaxFixedChars = 24;
// IFC's base-64 digits for GlobalId (not RFC 4648's order).
constexpr std::string_view kGuidAlphabet = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_$";
constexpr int kGuidChars = 22, kGuidLeadBits = 2, kGuidBitsPerChar = 6;  // 2 + 21 × 6 = 128 bits
// Longest piece of an offending text quoted in an error message.
constexpr std::size_t kQuoteChars = 40;

constexpr const char* kViewDefinition = "ViewDefinition [ReferenceView_V1.2]";
constexpr const char* kImplementationLevel = "2;1";
constexpr const char* kFileName = "roof.ifc";
constexpr const char* kSoftware = "jishou";
constexpr const char* kStoreyName = "roof level";
// Property set names kept in one place (the Pset_ prefix is the brief's; see the report).
constexpr const char* kComponentPset = "Pset_JishouComponent";
constexpr const char* kSurveyPset = "Pset_JishouSurvey";
constexpr const char* kBuildingPset = "Pset_JishouBuilding";

// The code point at s[i] (advancing i), nullopt for bytes that are not UTF-8 (bad lead or
// continuation, truncated, overlong, a surrogate, above U+10FFFF).
std::optional<char32_t> next_code_point(std::string_view s, std::size_t& i) {
  const unsigned lead = static_cast<unsigned char>(s[i]);
  if (lead < 0x80) return char32_t(s[i++]);
  std::size_t extra = 0;
  char32_t cp = 0, least = 0;
  if ((lead & 0xE0) == 0xC0) extra = 1, cp = lead & 0x1F, least = 0x80;
  else if ((lead & 0xF0) == 0xE0) extra = 2, cp = lead & 0x0F, least = 0x800;
  else if ((lead & 0xF8) == 0xF0) extra = 3, cp = lead & 0x07, least = 0x10000;
  else return std::nullopt;
  if (s.size() - i <= extra) return std::nullopt;
  for (std::size_t k = 1; k <= extra; ++k) {
    const unsigned c = static_cast<unsigned char>(s[i + k]);
    if ((c & 0xC0) != 0x80) return std::nullopt;
    cp = (cp << 6) | (c & 0x3F);
  }
  if (cp < least || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return std::nullopt;
  i += extra + 1;
  return cp;
}

// The start of a text with everything but printable ASCII shown as '?' (for error messages).
std::string quote_prefix(std::string_view s) {
  std::string out;
  for (char ch : s.substr(0, kQuoteChars)) out += (ch >= 0x20 && ch <= 0x7E) ? ch : '?';
  return s.size() > kQuoteChars ? out + "..." : out;
}

// One code point as UTF-16 code units in hex (the \X2\ form): a surrogate pair above U+FFFF.
void append_utf16_hex(std::string& out, char32_t cp) {
  if (cp < 0x10000) {
    out += fmt::format("{:04X}", unsigned(cp));
    return;
  }
  const unsigned v = unsigned(cp) - 0x10000;
  out += fmt::format("{:04X}{:04X}", 0xD800 + (v >> 10), 0xDC00 + (v & 0x3FF));
}

int hex_value(char ch) {
  if (ch >= '0' && ch <= '9') return ch - '0';
  if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
  if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
  return -1;
}

// The DATA section under construction: entities numbered #1, #2, … in the order they are added,
// each referring only to entities added before it (so no reference can dangle).
class StepFile {
 public:
  explicit StepFile(std::string where) : where_(std::move(where)) {}

  int add(std::string_view type, std::string_view args) {
    const int id = int(lines_.size()) + 1;
    check_refs(args, id);
    lines_.push_back(fmt::format("#{}={}({});", id, type, args));
    return id;
  }
  // The quoted GlobalId of `key`; a key used twice (two components with one id) is a DataError.
  std::string guid(const std::string& key) {
    const std::string g = ifc_guid(stable_id_hex(key));
    if (!guids_.insert(g).second) throw DataError(where_, fmt::format("two elements share the id \"{}\"", quote_prefix(key)));
    return "'" + g + "'";  // the alphabet has neither ' nor \, so no escaping
  }
  const std::string& where() const { return where_; }
  std::string data() const {
    std::string out;
    for (const auto& l : lines_) out += l + "\n";
    return out;
  }

 private:
  // Every #n outside string literals must name an entity already written (a bug otherwise).
  static void check_refs(std::string_view args, int id) {
    bool in_string = false;
    for (std::size_t i = 0; i < args.size(); ++i) {
      if (args[i] == '\'') in_string = !in_string;  // a doubled '' toggles twice
      if (in_string || args[i] != '#') continue;
      long n = 0;
      while (i + 1 < args.size() && args[i + 1] >= '0' && args[i + 1] <= '9') n = n * 10 + (args[++i] - '0');
      if (n < 1 || n >= id) throw std::logic_error(fmt::format("IFC writer: #{} refers to #{}", id, n));
    }
  }

  std::string where_;
  std::vector<std::string> lines_;
  std::set<std::string> guids_;
};

std::string ref(int id) { return fmt::format("#{}", id); }

std::string ref_list(const std::vector<int>& ids) {
  std::string out = "(";
  for (std::size_t i = 0; i < ids.size(); ++i) out += (i ? ",#" : "#") + std::to_string(ids[i]);
  return out + ")";
}

const char* roof_predefined_type(const std::string& form) {
  static const std::map<std::string, const char*> kTypes = {
      {"hip", ".HIP_ROOF."}, {"gable", ".GABLE_ROOF."}, {"gable_hip", ".HIPPED_GABLE_ROOF."}, {"pyramid", ".PAVILION_ROOF."}};
  if (form.empty()) return ".NOTDEFINED.";
  const auto it = kTypes.find(form);
  return it == kTypes.end() ? ".USERDEFINED." : it->second;  // USERDEFINED carries the form in ObjectType
}

// True when every directed edge of the triangles is used once and its reverse once: an oriented
// closed 2-manifold, which IfcTriangulatedFaceSet.Closed (a BOOLEAN, so .U. is not allowed) states.
bool is_closed(const std::vector<std::array<std::uint32_t, 3>>& faces) {
  std::vector<std::uint64_t> edges;
  edges.reserve(3 * faces.size());
  const auto key = [](std::uint32_t a, std::uint32_t b) { return (std::uint64_t(a) << 32) | b; };
  for (const auto& f : faces)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = f[std::size_t(k)], b = f[std::size_t((k + 1) % 3)];
      if (a == b) return false;
      edges.push_back(key(a, b));
    }
  std::sort(edges.begin(), edges.end());
  if (std::adjacent_find(edges.begin(), edges.end()) != edges.end()) return false;
  return std::all_of(edges.begin(), edges.end(), [&](std::uint64_t e) {
    return std::binary_search(edges.begin(), edges.end(), key(std::uint32_t(e & 0xFFFFFFFFu), std::uint32_t(e >> 32)));
  });
}

// Ids of the entities every part of the file refers to.
struct SharedIds {
  int origin = 0;       // IfcAxis2Placement3D at the origin, default axes
  int length_unit = 0;  // the metre
  int units = 0;
  int model = 0, body = 0;
  int axis = 0;         // the 'Axis' subcontext: 0 until a ridge needs it
  int storey = 0, storey_placement = 0;
};

class IfcWriter {
 public:
  IfcWriter(const ExportBuilding& b, const IfcSettings& s) : b_(b), s_(s), f_(b.id + "/" + kFileName) {}
  std::string run();

 private:
  std::string str(std::string_view field, std::string_view text) const;
  std::string opt_str(std::string_view field, std::string_view text) const {
    return text.empty() ? "$" : str(field, text);
  }
  std::string guid(std::string_view kind, std::string_view name = {}) { return f_.guid(stable_key(b_, kind, name)); }
  std::string coords(const Vector3d& p, std::string_view what) const;
  void append_coords(std::string& out, const Vector3d& p, std::string_view what) const;
  int point(const Vector3d& p, std::string_view what) { return f_.add("IFCCARTESIANPOINT", coords(p, what)); }
  std::string header() const;
  void write_units();
  void write_contexts();
  void write_georef();
  void write_spatial(int project);
  void write_site_psets(int site);
  int faceset(const std::vector<Vector3d>& pts, const std::vector<std::array<std::uint32_t, 3>>& faces,
              std::string_view what);
  int shape(int context, const char* id, const char* type, const std::vector<int>& items) {
    return f_.add("IFCSHAPEREPRESENTATION", fmt::format("#{},'{}','{}',{}", context, id, type, ref_list(items)));
  }
  int product_shape(const std::vector<int>& reps) { return f_.add("IFCPRODUCTDEFINITIONSHAPE", "$,$," + ref_list(reps)); }
  std::map<std::string, int> write_maps();
  int template_faceset(const std::string& code, const Matrix4d& T);
  int mapped_item(const ComponentOutcome& c, int map);
  int write_component(const ComponentOutcome& c, const std::map<std::string, int>& maps, int roof_placement);
  int roof_representation();
  int ridges_representation();
  int write_roof(int placement);
  int single_value(std::string_view name, const std::string& value) {
    return f_.add("IFCPROPERTYSINGLEVALUE", fmt::format("{},$,{},$", str("property name", name), value));
  }
  std::string typed_value(const std::string& key, const nlohmann::ordered_json& v) const;
  void write_pset(std::string_view kind, std::string_view name, const char* pset, const std::vector<int>& props, int object);
  void aggregate(std::string_view whole_name, int whole, const std::vector<int>& parts) {
    f_.add("IFCRELAGGREGATES", fmt::format("{},$,$,$,#{},{}", guid("aggregates", whole_name), whole, ref_list(parts)));
  }

  const ExportBuilding& b_;
  const IfcSettings& s_;
  StepFile f_;
  SharedIds ids_;
};

// ifc_string with the field named when the text is not UTF-8.
std::string IfcWriter::str(std::string_view field, std::string_view text) const {
  try {
    return ifc_string(text);
  } catch (const DataError& e) {
    throw DataError(f_.where(), fmt::format("{}: {}", field, e.what()));
  }
}

std::string IfcWriter::coords(const Vector3d& p, std::string_view what) const {
  std::string out;
  append_coords(out, p, what);
  return out;
}

void IfcWriter::append_coords(std::string& out, const Vector3d& p, std::string_view what) const {
  if (!p.allFinite()) throw DataError(f_.where(), fmt::format("{}: coordinates are not finite", what));
  out += '(';
  for (int k = 0; k < 3; ++k) {
    if (k) out += ',';
    append_ifc_real(out, p(k));
  }
  out += ')';
}

std::string IfcWriter::header() const {
  return fmt::format(
      "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(({}),{});\nFILE_NAME({},{},(''),(''),{},{},'');\n"
      "FILE_SCHEMA(('IFC4'));\nENDSEC;\n",
      ifc_string(kViewDefinition), ifc_string(kImplementationLevel), ifc_string(kFileName),
      str("timestamp", s_.timestamp), ifc_string(kSoftware), ifc_string(kSoftware));
}

void IfcWriter::write_units() {
  ids_.length_unit = f_.add("IFCSIUNIT", "*,.LENGTHUNIT.,$,.METRE.");
  const int area = f_.add("IFCSIUNIT", "*,.AREAUNIT.,$,.SQUARE_METRE.");
  const int volume = f_.add("IFCSIUNIT", "*,.VOLUMEUNIT.,$,.CUBIC_METRE.");
  const int angle = f_.add("IFCSIUNIT", "*,.PLANEANGLEUNIT.,$,.RADIAN.");
  ids_.units = f_.add("IFCUNITASSIGNMENT", ref_list({ids_.length_unit, area, volume, angle}));
}

void IfcWriter::write_contexts() {
  ids_.origin = f_.add("IFCAXIS2PLACEMENT3D", fmt::format("#{},$,$", point(Vector3d::Zero(), "origin")));
  ids_.model = f_.add("IFCGEOMETRICREPRESENTATIONCONTEXT",
                      fmt::format("$,'Model',3,{},#{},$", ifc_real(kContextPrecision), ids_.origin));
  // A subcontext's dimension, precision, placement and north are derived from its parent (*).
  ids_.body = f_.add("IFCGEOMETRICREPRESENTATIONSUBCONTEXT", fmt::format("'Body','Model',*,*,*,*,#{},$,.MODEL_VIEW.,$", ids_.model));
}

// The survey frame: local = survey − offset, so the map conversion's false origin is the offset.
void IfcWriter::write_georef() {
  if (b_.crs.empty()) return;
  const int crs = f_.add("IFCPROJECTEDCRS", fmt::format("{},$,$,$,$,$,#{}", str("crs", b_.crs), ids_.length_unit));
  const Vector3d& o = b_.offset;
  if (!o.allFinite()) throw DataError(f_.where(), "survey offset is not finite");
  f_.add("IFCMAPCONVERSION", fmt::format("#{},#{},{},{},{},1.,0.,1.", ids_.model, crs, ifc_real(o.x()),
                                         ifc_real(o.y()), ifc_real(o.z())));
}

void IfcWriter::write_spatial(int project) {
  const std::string name = b_.name.empty() ? b_.id : b_.name;
  const int site_pl = f_.add("IFCLOCALPLACEMENT", fmt::format("$,#{}", ids_.origin));
  const int site = f_.add("IFCSITE", fmt::format("{},$,'site',$,$,#{},$,$,.ELEMENT.,$,$,$,$,$", guid("site"), site_pl));
  const int building_pl = f_.add("IFCLOCALPLACEMENT", fmt::format("#{},#{}", site_pl, ids_.origin));
  const int building = f_.add("IFCBUILDING", fmt::format("{},$,{},$,$,#{},$,$,.ELEMENT.,$,$,$", guid("building"),
                                                        str("building name", name), building_pl));
  ids_.storey_placement = f_.add("IFCLOCALPLACEMENT", fmt::format("#{},#{}", building_pl, ids_.origin));
  ids_.storey = f_.add("IFCBUILDINGSTOREY", fmt::format("{},$,{},$,$,#{},$,$,.ELEMENT.,$", guid("storey"),
                                                       ifc_string(kStoreyName), ids_.storey_placement));
  aggregate("project", project, {site});
  aggregate("site", site, {building});
  aggregate("building", building, {ids_.storey});
  write_site_psets(site);
  // The building's own facts, so that they travel with the file.
  std::vector<int> props = {single_value("BuildingId", "IFCLABEL(" + str("building id", b_.id) + ")"),
                            single_value("RoofType", b_.roof_type.empty() ? "$" : "IFCLABEL(" + str("roof type", b_.roof_type) + ")"),
                            single_value("RoofForm", b_.roof_form.empty() ? "$" : "IFCLABEL(" + str("roof form", b_.roof_form) + ")"),
                            single_value("Grade", b_.grade < 0 ? "$" : fmt::format("IFCINTEGER({})", b_.grade))};
  write_pset("pset", "building", kBuildingPset, props, building);
}

// The offset and crs on the site, always (the map conversion exists only with a crs).
void IfcWriter::write_site_psets(int site) {
  const Vector3d& o = b_.offset;
  if (!o.allFinite()) throw DataError(f_.where(), "survey offset is not finite");
  std::vector<int> props;
  const char* axes[] = {"SurveyOffsetX", "SurveyOffsetY", "SurveyOffsetZ"};
  for (int k = 0; k < 3; ++k) props.push_back(single_value(axes[k], "IFCLENGTHMEASURE(" + ifc_real(o(k)) + ")"));
  props.push_back(single_value("CRS", "IFCLABEL(" + str("crs", b_.crs.empty() ? "none" : b_.crs) + ")"));
  write_pset("pset", "survey", kSurveyPset, props, site);
}

void IfcWriter::write_pset(std::string_view kind, std::string_view name, const char* pset, const std::vector<int>& props,
                           int object) {
  const int set = f_.add("IFCPROPERTYSET", fmt::format("{},$,{},$,{}", guid(kind, name), ifc_string(pset), ref_list(props)));
  f_.add("IFCRELDEFINESBYPROPERTIES", fmt::format("{},$,$,$,(#{}),#{}", guid(std::string(kind) + "_rel", name), object, set));
}

int IfcWriter::faceset(const std::vector<Vector3d>& pts, const std::vector<std::array<std::uint32_t, 3>>& faces,
                       std::string_view what) {
  if (faces.empty()) throw DataError(f_.where(), fmt::format("{}: mesh has no triangles", what));
  std::string list = "(";
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (i) list += ',';
    append_coords(list, pts[i], what);
  }
  list += ')';
  const int points = f_.add("IFCCARTESIANPOINTLIST3D", list);
  std::string index = "(";
  char buf[16];
  for (std::size_t i = 0; i < faces.size(); ++i) {
    const auto& t = faces[i];
    if (std::max({t[0], t[1], t[2]}) >= pts.size())
      throw DataError(f_.where(), fmt::format("{}: face {} has an index beyond its {} vertices", what, i, pts.size()));
    index += i ? ",(" : "(";
    for (std::size_t k = 0; k < 3; ++k) {  // STEP lists are 1-based
      if (k) index += ',';
      const auto r = std::to_chars(buf, buf + sizeof buf, t[k] + 1);
      index.append(buf, std::size_t(r.ptr - buf));
    }
    index += ')';
  }
  index += ")";
  return f_.add("IFCTRIANGULATEDFACESET", fmt::format("#{},$,{},{},$", points, is_closed(faces) ? ".T." : ".F.", index));
}

// The template of `code` with T applied to its vertices (identity: the template frame).
int IfcWriter::template_faceset(const std::string& code, const Matrix4d& T) {
  const Mesh& m = b_.mesh(code);
  std::vector<Vector3d> pts(m.vertices.size());
  for (std::size_t i = 0; i < pts.size(); ++i) pts[i] = T.topLeftCorner<3, 3>() * m.vertex(i) + T.topRightCorner<3, 1>();
  return faceset(pts, m.faces, "template " + code);
}

std::map<std::string, int> IfcWriter::write_maps() {
  std::map<std::string, int> maps;
  if (s_.baked) return maps;
  for (const std::string& code : instanced_codes(b_)) {
    const int rep = shape(ids_.body, "Body", "Tessellation", {template_faceset(code, Matrix4d::Identity())});
    maps[code] = f_.add("IFCREPRESENTATIONMAP", fmt::format("#{},#{}", ids_.origin, rep));
  }
  return maps;
}

// The template placed by the fit: the columns of its rotation as axes, its per-axis scale.
int IfcWriter::mapped_item(const ComponentOutcome& c, int map) {
  const std::string what = "component " + c.detection;
  if (!c.scale.allFinite() || c.scale.minCoeff() <= 0)
    throw DataError(f_.where(), fmt::format("{}: scale must be finite and > 0", what));
  const Matrix3d R = fit_rotation(c);
  const Vector3d t = local_transform(c, b_.offset).topRightCorner<3, 1>();
  int axis[3];
  for (int k = 0; k < 3; ++k) axis[k] = f_.add("IFCDIRECTION", coords(R.col(k), what));
  const int origin = point(t, what);
  // IFC4 order: Axis1, Axis2, LocalOrigin, Scale, Axis3, Scale2, Scale3.
  const int op = f_.add("IFCCARTESIANTRANSFORMATIONOPERATOR3DNONUNIFORM",
                        fmt::format("#{},#{},#{},{},#{},{},{}", axis[0], axis[1], origin, ifc_real(c.scale.x()), axis[2],
                                    ifc_real(c.scale.y()), ifc_real(c.scale.z())));
  return f_.add("IFCMAPPEDITEM", fmt::format("#{},#{}", map, op));
}

std::string IfcWriter::typed_value(const std::string& key, const nlohmann::ordered_json& v) const {
  static const std::set<std::string> kLengths = {"rms_m"};  // metres: a length, not a bare real
  static const std::set<std::string> kTexts = {"reason"};   // free text, may pass IfcLabel's 255
  if (v.is_null()) return "$";
  if (v.is_boolean()) return v.get<bool>() ? "IFCBOOLEAN(.T.)" : "IFCBOOLEAN(.F.)";
  if (v.is_number_integer()) return fmt::format("IFCINTEGER({})", v.get<long long>());
  if (v.is_number()) {
    const double d = v.get<double>();
    if (!std::isfinite(d)) return "$";
    return fmt::format("{}({})", kLengths.count(key) ? "IFCLENGTHMEASURE" : "IFCREAL", ifc_real(d));
  }
  const std::string text = v.is_string() ? v.get<std::string>() : v.dump();
  return fmt::format("{}({})", kTexts.count(key) || !v.is_string() ? "IFCTEXT" : "IFCLABEL", str(key, text));
}

// IfcBuildingElementProxy: IFC4 has no class for roof ornaments (IfcRoof's parts are slabs and
// members; IfcBuildingElementPart is for parts of an element's layered make-up, with no fitting
// type), and the proxy with PredefinedType USERDEFINED and ObjectType = the category is the
// schema's way to carry such an element while keeping it a building element under the roof.
int IfcWriter::write_component(const ComponentOutcome& c, const std::map<std::string, int>& maps, int roof_placement) {
  const nlohmann::ordered_json a = component_attributes(b_, c);
  int item = 0, rep = 0;
  if (s_.baked) {
    item = template_faceset(c.code, local_transform(c, b_.offset));
    rep = shape(ids_.body, "Body", "Tessellation", {item});
  } else {
    item = mapped_item(c, maps.at(c.code));
    rep = shape(ids_.body, "Body", "MappedRepresentation", {item});
  }
  const int pds = product_shape({rep});
  // Placed relative to the roof: IFC4 places an aggregated part relative to its whole's placement.
  const int pl = f_.add("IFCLOCALPLACEMENT", fmt::format("#{},#{}", roof_placement, ids_.origin));
  const int el = f_.add("IFCBUILDINGELEMENTPROXY",
                        fmt::format("{},$,{},{},{},#{},#{},{},.USERDEFINED.", guid("component", c.detection),
                                    str("element name", c.detection + " " + c.code),
                                    opt_str("name_english", a["name_english"].get<std::string>()),
                                    str("category", a["category"].get<std::string>()), pl, pds, str("detection", c.detection)));
  std::vector<int> props;
  for (const auto& [key, value] : a.items()) props.push_back(single_value(key, typed_value(key, value)));
  write_pset("pset_component", c.detection, kComponentPset, props, el);
  return el;
}

// The fitted roof body in the local frame (Body), and its ridges as polylines (Axis).
int IfcWriter::roof_representation() {
  const Mesh& m = *b_.roof_body;
  const Vector3d shift = m.origin - b_.offset;  // in doubles first: the origin is survey-sized
  std::vector<Vector3d> pts(m.vertices.size());
  for (std::size_t i = 0; i < pts.size(); ++i) pts[i] = shift + m.vertices[i].cast<double>();
  std::vector<int> reps = {shape(ids_.body, "Body", "Tessellation", {faceset(pts, m.faces, "roof body")})};
  if (!b_.ridges.empty()) reps.push_back(ridges_representation());
  return product_shape(reps);
}

int IfcWriter::ridges_representation() {
  ids_.axis = f_.add("IFCGEOMETRICREPRESENTATIONSUBCONTEXT", fmt::format("'Axis','Model',*,*,*,*,#{},$,.GRAPH_VIEW.,$", ids_.model));
  std::vector<int> lines;
  for (std::size_t r = 0; r < b_.ridges.size(); ++r) {
    const std::string what = fmt::format("ridge {} ({})", r, quote_prefix(b_.ridges[r].kind));
    if (b_.ridges[r].points.size() < 2) throw DataError(f_.where(), what + ": fewer than 2 points");
    std::vector<int> pts;
    for (const Vector3d& p : b_.ridges[r].points) pts.push_back(point(p - b_.offset, what));
    lines.push_back(f_.add("IFCPOLYLINE", ref_list(pts)));
  }
  return shape(ids_.axis, "Axis", "Curve3D", lines);
}

int IfcWriter::write_roof(int placement) {
  const int rep = b_.roof_body ? roof_representation() : 0;
  const char* type = roof_predefined_type(b_.roof_form);
  const bool user = std::string_view(type) == ".USERDEFINED.";
  return f_.add("IFCROOF", fmt::format("{},$,'roof',$,{},#{},{},{},{}", guid("roof"), user ? str("roof form", b_.roof_form) : "$",
                                       placement, rep ? ref(rep) : "$", opt_str("roof type", b_.roof_type), type));
}

std::string IfcWriter::run() {
  const std::string head = header();
  write_units();
  write_contexts();
  const std::string name = b_.name.empty() ? b_.id : b_.name;
  const int project = f_.add("IFCPROJECT", fmt::format("{},$,{},$,$,$,$,(#{}),#{}", guid("project"), str("building name", name),
                                                       ids_.model, ids_.units));
  write_georef();
  write_spatial(project);
  const int roof_pl = f_.add("IFCLOCALPLACEMENT", fmt::format("#{},#{}", ids_.storey_placement, ids_.origin));
  const int roof = write_roof(roof_pl);
  const std::map<std::string, int> maps = write_maps();
  std::vector<int> parts;
  for (std::size_t i : placed_instances(b_)) parts.push_back(write_component(b_.components[i], maps, roof_pl));
  if (!parts.empty()) aggregate("roof", roof, parts);  // RelatedObjects is SET [1:?]
  f_.add("IFCRELCONTAINEDINSPATIALSTRUCTURE", fmt::format("{},$,$,$,(#{}),#{}", guid("contains", "storey"), roof, ids_.storey));
  return head + "DATA;\n" + f_.data() + "ENDSEC;\nEND-ISO-10303-21;\n";
}

}  // namespace

std::string ifc_string(std::string_view utf8) {
  std::string out = "'";
  bool wide = false;  // inside a \X2\ … \X0\ run
  std::size_t i = 0;
  while (i < utf8.size()) {
    const std::size_t at = i;
    const auto cp = next_code_point(utf8, i);
    if (!cp) throw DataError(fmt::format("text \"{}\": invalid UTF-8 at byte {}", quote_prefix(utf8), at));
    const bool plain = *cp >= 0x20 && *cp <= 0x7E;  // STEP's printable characters
    if (plain) {
      if (wide) out += "\\X0\\", wide = false;
      out += *cp == '\'' ? "''" : *cp == '\\' ? "\\\\" : std::string(1, char(*cp));
      continue;
    }
    if (!wide) out += "\\X2\\", wide = true;
    append_utf16_hex(out, *cp);
  }
  if (wide) out += "\\X0\\";
  return out + "'";
}

std::string ifc_guid(std::string_view hex32) {
  if (hex32.size() != 32 || !std::all_of(hex32.begin(), hex32.end(), [](char ch) { return hex_value(ch) >= 0; }))
    throw DataError(fmt::format("GlobalId source \"{}\": not 32 hex digits", quote_prefix(hex32)));
  // The 128 bits most significant first; the first character takes 2 bits, each other 6.
  const auto bit = [&](int i) { return (hex_value(hex32[std::size_t(i / 4)]) >> (3 - i % 4)) & 1; };
  std::string out;
  int pos = 0;
  for (int k = 0; k < kGuidChars; ++k) {
    int v = 0;
    for (int j = 0; j < (k == 0 ? kGuidLeadBits : kGuidBitsPerChar); ++j) v = 2 * v + bit(pos++);
    out += kGuidAlphabet[std::size_t(v)];
  }
  return out;
}

void append_ifc_real(std::string& out, double v) {
  if (!std::isfinite(v)) throw DataError(fmt::format("real {}: not finite", v));
  if (v == 0) v = 0;  // −0 prints as 0
  char buf[512];      // the longest fixed text of a double (~310 digits) fits
  const char* const b = buf;
  auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed);
  if (r.ec == std::errc{} && std::size_t(r.ptr - b) <= kMaxFixedChars) {
    out.append(b, std::size_t(r.ptr - b));
    if (std::find(b, static_cast<const char*>(r.ptr), '.') == r.ptr) out += '.';  // STEP reals need the point
    return;
  }
  r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::scientific);
  const char* e = std::find(b, static_cast<const char*>(r.ptr), 'e');
  out.append(b, std::size_t(e - b));
  if (std::find(b, e, '.') == e) out += '.';
  out += 'E';
  out.append(e + 1, std::size_t(r.ptr - (e + 1)));
}

std::string ifc_real(double v) {
  std::string s;
  append_ifc_real(s, v);
  return s;
}

std::string ifc_text(const ExportBuilding& b, const IfcSettings& s) { return IfcWriter(b, s).run(); }

}  // namespace jishou
