#include "detection/cameras.hpp"

#include <fmt/format.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <set>
#include <sstream>

#include "detection/imaging_module.hpp"
#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "library/text_scan.hpp"

namespace jishou {
namespace fs = std::filesystem;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

// COLMAP's other models, by id, so that a file using one is refused by name.
const char* const kOtherModels[] = {"OPENCV_FISHEYE", "FULL_OPENCV", "FOV", "SIMPLE_RADIAL_FISHEYE",
                                    "RADIAL_FISHEYE", "THIN_PRISM_FISHEYE", "RAD_TAN_THIN_PRISM_FISHEYE"};
constexpr int kReadModels = 5;

std::string trim(std::string_view s) {
  std::size_t a = 0, b = s.size();
  while (a < b && text::is_space(s[a])) ++a;
  while (b > a && text::is_space(s[b - 1])) --b;
  return std::string(s.substr(a, b - a));
}

// Lines of a text file with 1-based numbers.
std::vector<std::string> lines_of(const fs::path& file) {
  const std::string all = read_file(file);
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start < all.size()) {
    std::size_t end = all.find('\n', start);
    if (end == std::string::npos) end = all.size();
    std::string line = all.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    out.push_back(std::move(line));
    start = end + 1;
  }
  return out;
}

double number_at(std::string_view w, const fs::path& file, std::size_t line, const char* what) {
  const auto v = text::parse_number(w);
  if (!v || !std::isfinite(*v))
    throw DataError(file, fmt::format("line {}: {} '{}' is not a finite number", line, what, text::printable(w)));
  return *v;
}

long long integer_at(std::string_view w, const fs::path& file, std::size_t line, const char* what, long long lo,
                     long long hi) {
  const double v = number_at(w, file, line, what);
  if (v != std::floor(v) || v < double(lo) || v > double(hi))
    throw DataError(file, fmt::format("line {}: {} '{}' must be an integer in {}..{}", line, what, text::printable(w), lo, hi));
  return static_cast<long long>(v);
}

void check_camera(const Camera& c, const fs::path& file, const std::string& where) {
  if (c.width <= 0 || c.height <= 0 || c.width > 1000000 || c.height > 1000000)
    throw DataError(file, fmt::format("{}: image size {}×{} is not positive (or absurd)", where, c.width, c.height));
  for (double p : c.params)
    if (!std::isfinite(p)) throw DataError(file, where + ": a parameter is not finite");
  if (!(c.fx() > 0) || !(c.fy() > 0)) throw DataError(file, where + ": focal length must be > 0");
}

Eigen::Quaterniond unit_quaternion(double w, double x, double y, double z, const fs::path& file, const std::string& where) {
  Eigen::Quaterniond q(w, x, y, z);
  const double n = q.norm();
  if (!std::isfinite(n) || n < 1e-9) throw DataError(file, where + ": the rotation quaternion is zero or not finite");
  if (std::abs(n - 1) > 1e-3) throw DataError(file, fmt::format("{}: the rotation quaternion has norm {} (need 1)", where, n));
  q.normalize();
  return q;
}

void check_references(const CameraSet& set, const fs::path& file) {
  std::set<int> ids;
  std::set<std::string> names;
  for (const auto& im : set.images) {
    if (!set.cameras.count(im.camera_id))
      throw DataError(file, fmt::format("image {} ({}) refers to camera {}, which is not in the cameras file", im.id,
                                        im.name, im.camera_id));
    if (!ids.insert(im.id).second) throw DataError(file, fmt::format("image id {} appears twice", im.id));
    if (!names.insert(im.name).second) throw DataError(file, fmt::format("image name '{}' appears twice", im.name));
  }
}

// A little-endian reader over a whole file, with the offset for error messages.
struct BinReader {
  const fs::path& file;
  std::string data;
  std::size_t pos = 0;
  template <class T>
  T get(const char* what) {
    if (pos + sizeof(T) > data.size())
      throw DataError(file, fmt::format("truncated at byte {} (reading {})", pos, what));
    T v;
    std::memcpy(&v, data.data() + pos, sizeof(T));  // the machines we build for are little-endian
    pos += sizeof(T);
    return v;
  }
  void skip(std::uint64_t n, const char* what) {
    if (n > data.size() - pos) throw DataError(file, fmt::format("truncated at byte {} (reading {})", pos, what));
    pos += std::size_t(n);
  }
  std::string cstring(const char* what) {
    const std::size_t end = data.find('\0', pos);
    if (end == std::string::npos) throw DataError(file, fmt::format("truncated at byte {} (reading {})", pos, what));
    std::string s = data.substr(pos, end - pos);
    pos = end + 1;
    return s;
  }
};
static_assert(std::endian::native == std::endian::little, "COLMAP binary files are little-endian");

std::string model_name_list() {
  std::string s;
  for (int i = 0; i < kReadModels; ++i) s += std::string(i ? " " : "") + to_string(CameraModel(i));
  return s;
}

}  // namespace

const char* to_string(CameraModel m) {
  switch (m) {
    case CameraModel::simple_pinhole: return "SIMPLE_PINHOLE";
    case CameraModel::pinhole: return "PINHOLE";
    case CameraModel::simple_radial: return "SIMPLE_RADIAL";
    case CameraModel::radial: return "RADIAL";
    case CameraModel::opencv: return "OPENCV";
  }
  return "?";
}

int camera_param_count(CameraModel m) {
  switch (m) {
    case CameraModel::simple_pinhole: return 3;
    case CameraModel::pinhole: return 4;
    case CameraModel::simple_radial: return 4;
    case CameraModel::radial: return 5;
    case CameraModel::opencv: return 8;
  }
  return 0;
}

std::optional<CameraModel> camera_model_from_name(const std::string& name, std::string& why) {
  for (int i = 0; i < kReadModels; ++i)
    if (name == to_string(CameraModel(i))) return CameraModel(i);
  bool known = false;
  for (const char* o : kOtherModels) known = known || name == o;
  why = known ? fmt::format("camera model {} is not supported (supported: {})", name, model_name_list())
              : fmt::format("unknown camera model '{}' (supported: {})", text::printable(name), model_name_list());
  return std::nullopt;
}

std::optional<CameraModel> camera_model_from_id(int id, std::string& why) {
  if (id >= 0 && id < kReadModels) return CameraModel(id);
  const int other = id - kReadModels;
  if (other >= 0 && other < int(std::size(kOtherModels)))
    why = fmt::format("camera model {} (id {}) is not supported (supported: {})", kOtherModels[other], id, model_name_list());
  else
    why = fmt::format("unknown camera model id {} (supported: {})", id, model_name_list());
  return std::nullopt;
}

double Camera::fx() const { return params.empty() ? 0 : params[0]; }
double Camera::fy() const {
  return model == CameraModel::pinhole || model == CameraModel::opencv ? params.at(1) : fx();
}
double Camera::cx() const {
  return model == CameraModel::pinhole || model == CameraModel::opencv ? params.at(2) : params.at(1);
}
double Camera::cy() const {
  return model == CameraModel::pinhole || model == CameraModel::opencv ? params.at(3) : params.at(2);
}

Vector2d Camera::to_pixel(const Vector2d& n) const {
  const double u = n.x(), v = n.y(), r2 = u * u + v * v;
  double du = 0, dv = 0;
  switch (model) {
    case CameraModel::simple_pinhole:
    case CameraModel::pinhole: break;
    case CameraModel::simple_radial: du = u * params[3] * r2, dv = v * params[3] * r2; break;
    case CameraModel::radial: {
      const double radial = params[3] * r2 + params[4] * r2 * r2;
      du = u * radial, dv = v * radial;
      break;
    }
    case CameraModel::opencv: {
      const double k1 = params[4], k2 = params[5], p1 = params[6], p2 = params[7];
      const double radial = k1 * r2 + k2 * r2 * r2;
      du = u * radial + 2 * p1 * u * v + p2 * (r2 + 2 * u * u);
      dv = v * radial + 2 * p2 * u * v + p1 * (r2 + 2 * v * v);
      break;
    }
  }
  return {fx() * (u + du) + cx(), fy() * (v + dv) + cy()};
}

const Camera& CameraSet::camera_of(const ImagePose& im) const {
  auto it = cameras.find(im.camera_id);
  if (it == cameras.end()) throw DataError(fmt::format("image {} refers to camera {}, which is not in the set", im.name, im.camera_id));
  return it->second;
}

const ImagePose* CameraSet::find(const std::string& name) const {
  for (const auto& im : images)
    if (im.name == name) return &im;
  return nullptr;
}

std::optional<Projection> project(const Camera& cam, const ImagePose& im, const Vector3d& world) {
  const Vector3d c = im.R() * world + im.t;
  if (c.z() <= 1e-9) return std::nullopt;
  return Projection{cam.to_pixel(Vector2d(c.x() / c.z(), c.y() / c.z())), c.z()};
}

CameraSet read_colmap_text(const fs::path& dir) {
  CameraSet set;
  const fs::path cf = dir / "cameras.txt", imf = dir / "images.txt";
  {
    const auto lines = lines_of(cf);
    std::vector<std::string_view> w;
    for (std::size_t i = 0; i < lines.size(); ++i) {
      const std::size_t ln = i + 1;
      text::split_words(lines[i], w);
      if (w.empty() || w[0][0] == '#') continue;
      if (w.size() < 4) throw DataError(cf, fmt::format("line {}: expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]", ln));
      Camera c;
      c.id = int(integer_at(w[0], cf, ln, "camera id", 0, 2147483647));
      std::string why;
      const auto m = camera_model_from_name(std::string(w[1]), why);
      if (!m) throw DataError(cf, fmt::format("line {}: {}", ln, why));
      c.model = *m;
      c.width = int(integer_at(w[2], cf, ln, "width", 1, 1000000));
      c.height = int(integer_at(w[3], cf, ln, "height", 1, 1000000));
      const int n = camera_param_count(c.model);
      if (int(w.size()) != 4 + n)
        throw DataError(cf, fmt::format("line {}: {} takes {} parameters, found {}", ln, to_string(c.model), n, w.size() - 4));
      for (int k = 0; k < n; ++k) c.params.push_back(number_at(w[std::size_t(4 + k)], cf, ln, "camera parameter"));
      check_camera(c, cf, fmt::format("line {}", ln));
      if (!set.cameras.emplace(c.id, c).second) throw DataError(cf, fmt::format("line {}: camera id {} appears twice", ln, c.id));
    }
  }
  const auto lines = lines_of(imf);
  std::vector<std::string_view> w;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::size_t ln = i + 1;
    text::split_words(lines[i], w);
    if (w.empty() || w[0][0] == '#') continue;
    if (w.size() < 10)
      throw DataError(imf, fmt::format("line {}: expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME", ln));
    ImagePose im;
    im.id = int(integer_at(w[0], imf, ln, "image id", 0, 2147483647));
    double v[7];
    for (int k = 0; k < 7; ++k) v[k] = number_at(w[std::size_t(1 + k)], imf, ln, k < 4 ? "quaternion" : "translation");
    im.q = unit_quaternion(v[0], v[1], v[2], v[3], imf, fmt::format("line {}", ln));
    im.t = Vector3d(v[4], v[5], v[6]);
    im.camera_id = int(integer_at(w[8], imf, ln, "camera id", 0, 2147483647));
    // The name is the rest of the line after the ninth field (spaces inside it kept).
    const std::string_view line = lines[i];
    const std::size_t name_at = std::size_t(w[9].data() - line.data());
    im.name = trim(line.substr(name_at));
    set.images.push_back(std::move(im));
    // The next line holds the image's 2D points (X Y POINT3D_ID triples), possibly empty.
    if (i + 1 < lines.size()) {
      ++i;
      text::split_words(lines[i], w);
      if (w.size() % 3 != 0)
        throw DataError(imf, fmt::format("line {}: POINTS2D must be (X, Y, POINT3D_ID) triples, found {} values", i + 1, w.size()));
      for (std::size_t k = 0; k < w.size(); ++k) number_at(w[k], imf, i + 1, "POINTS2D value");
    }
  }
  check_references(set, imf);
  return set;
}

CameraSet read_colmap_binary(const fs::path& dir) {
  CameraSet set;
  const fs::path cf = dir / "cameras.bin", imf = dir / "images.bin";
  {
    BinReader r{cf, read_file(cf)};
    const auto n = r.get<std::uint64_t>("the camera count");
    if (n > r.data.size() / 24) throw DataError(cf, fmt::format("camera count {} does not fit the file's {} bytes", n, r.data.size()));
    for (std::uint64_t k = 0; k < n; ++k) {
      const std::string where = fmt::format("camera {} (byte {})", k, r.pos);
      Camera c;
      c.id = r.get<std::int32_t>("camera id");
      std::string why;
      const auto m = camera_model_from_id(r.get<std::int32_t>("camera model"), why);
      if (!m) throw DataError(cf, where + ": " + why);
      c.model = *m;
      const auto wd = r.get<std::uint64_t>("width"), ht = r.get<std::uint64_t>("height");
      if (wd == 0 || ht == 0 || wd > 1000000 || ht > 1000000)
        throw DataError(cf, fmt::format("{}: image size {}×{} is not positive (or absurd)", where, wd, ht));
      c.width = int(wd), c.height = int(ht);
      for (int p = 0; p < camera_param_count(c.model); ++p) c.params.push_back(r.get<double>("camera parameter"));
      check_camera(c, cf, where);
      if (!set.cameras.emplace(c.id, c).second) throw DataError(cf, fmt::format("{}: camera id {} appears twice", where, c.id));
    }
    if (r.pos != r.data.size()) throw DataError(cf, fmt::format("{} bytes left over after {} cameras", r.data.size() - r.pos, n));
  }
  BinReader r{imf, read_file(imf)};
  const auto n = r.get<std::uint64_t>("the image count");
  if (n > r.data.size() / 73) throw DataError(imf, fmt::format("image count {} does not fit the file's {} bytes", n, r.data.size()));
  for (std::uint64_t k = 0; k < n; ++k) {
    const std::string where = fmt::format("image {} (byte {})", k, r.pos);
    ImagePose im;
    im.id = r.get<std::int32_t>("image id");
    double v[7];
    for (double& x : v) x = r.get<double>("pose");
    for (double x : v)
      if (!std::isfinite(x)) throw DataError(imf, where + ": pose not finite");
    im.q = unit_quaternion(v[0], v[1], v[2], v[3], imf, where);
    im.t = Vector3d(v[4], v[5], v[6]);
    im.camera_id = r.get<std::int32_t>("camera id");
    im.name = r.cstring("image name");
    if (im.name.empty()) throw DataError(imf, where + ": empty image name");
    const auto points = r.get<std::uint64_t>("the 2D point count");
    if (points > (r.data.size() - r.pos) / 24) throw DataError(imf, fmt::format("{}: truncated 2D points", where));
    r.skip(points * 24, "2D points");
    set.images.push_back(std::move(im));
  }
  if (r.pos != r.data.size()) throw DataError(imf, fmt::format("{} bytes left over after {} images", r.data.size() - r.pos, n));
  check_references(set, imf);
  return set;
}

CameraSet read_bundler(const fs::path& out_file, const fs::path& list_file,
                       const std::function<std::pair<int, int>(const std::string&)>& image_size) {
  // The image list: a name per line, optionally followed by "0 focal" (names may hold spaces).
  std::vector<std::string> names;
  {
    const auto lines = lines_of(list_file);
    std::vector<std::string_view> w;
    for (std::size_t i = 0; i < lines.size(); ++i) {
      text::split_words(lines[i], w);
      if (w.empty()) continue;
      std::string name = trim(lines[i]);
      if (w.size() >= 3 && text::parse_number(w[w.size() - 1]) && text::parse_number(w[w.size() - 2]))
        name = trim(std::string_view(lines[i]).substr(0, std::size_t(w[w.size() - 2].data() - lines[i].data())));
      names.push_back(name);
    }
  }
  const auto lines = lines_of(out_file);
  std::size_t li = 0;
  std::vector<std::string_view> w;
  auto next = [&](std::size_t want, const char* what) {
    w.clear();
    while (li < lines.size()) {
      text::split_words(lines[li++], w);
      if (!w.empty() && w[0][0] != '#') break;
      w.clear();
    }
    if (w.size() != want)
      throw DataError(out_file, fmt::format("line {}: expected {} ({} numbers)", li, what, want));
    double v[3];
    for (std::size_t k = 0; k < want; ++k) v[k] = number_at(w[k], out_file, li, what);
    return Vector3d(v[0], v[1], want > 2 ? v[2] : 0.0);
  };
  if (lines.empty() || lines[0].rfind("# Bundle file v0.3", 0) != 0)
    throw DataError(out_file, "line 1: expected '# Bundle file v0.3'");
  const Vector3d counts = next(2, "num_cameras num_points");
  if (counts.x() < 0 || counts.x() != std::floor(counts.x()) || counts.x() > 1e7)
    throw DataError(out_file, fmt::format("line {}: bad camera count", li));
  const std::size_t n = std::size_t(counts.x());
  if (n != names.size())
    throw DataError(out_file, fmt::format("{} cameras but the image list {} names {} images", n, list_file.string(), names.size()));
  CameraSet set;
  const Eigen::Matrix3d flip = Eigen::Vector3d(1, -1, -1).asDiagonal();
  for (std::size_t k = 0; k < n; ++k) {
    const Vector3d fk = next(3, "f k1 k2");
    Eigen::Matrix3d R;
    for (int r = 0; r < 3; ++r) R.row(r) = next(3, "a rotation row").transpose();
    const Vector3d t = next(3, "the translation");
    if (fk.x() == 0) continue;  // a camera Bundler could not register
    if (fk.x() < 0) throw DataError(out_file, fmt::format("camera {}: negative focal length", k));
    if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-3 || R.determinant() < 0)
      throw DataError(out_file, fmt::format("camera {}: R is not a rotation", k));
    const auto [wd, ht] = image_size(names[k]);
    Camera c;
    c.id = int(k) + 1;
    c.model = CameraModel::radial;
    c.width = wd, c.height = ht;
    c.params = {fk.x(), wd / 2.0, ht / 2.0, fk.y(), fk.z()};
    check_camera(c, out_file, fmt::format("camera {}", k));
    ImagePose im;
    im.id = int(k) + 1;
    im.camera_id = c.id;
    im.name = names[k];
    // Bundler's camera frame (x right, y up, looking down −z) → COLMAP's (x right, y down, +z).
    const Eigen::Matrix3d Rc = flip * R;
    im.q = Eigen::Quaterniond(Rc).normalized();
    im.t = flip * t;
    set.cameras.emplace(c.id, c);
    set.images.push_back(im);
  }
  check_references(set, out_file);
  return set;
}

std::pair<int, int> stored_image_size(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw MissingInput(file, "image not found");
  std::pair<int, int> wh{0, 0};
  std::string error;
  if (!imaging().stored_size(file.string(), wh.first, wh.second, error))
    throw DataError(file, "not an image OpenImageIO can read: " + error);
  return wh;
}

CameraSet read_cameras(const fs::path& path, const fs::path& images_dir) {
  std::error_code ec;
  auto has = [&](const fs::path& d, const char* a, const char* b) {
    return fs::is_regular_file(d / a, ec) && fs::is_regular_file(d / b, ec);
  };
  if (fs::is_directory(path, ec)) {
    if (has(path, "cameras.txt", "images.txt")) return read_colmap_text(path);
    if (has(path, "cameras.bin", "images.bin")) return read_colmap_binary(path);
    throw MissingInput(path, "no COLMAP model here (need cameras.txt + images.txt or cameras.bin + images.bin)");
  }
  if (!fs::exists(path, ec)) throw MissingInput(path, "camera poses not found");
  const std::string name = path.filename().string(), ext = path.extension().string();
  if (name == "cameras.txt" || name == "images.txt") return read_colmap_text(path.parent_path());
  if (name == "cameras.bin" || name == "images.bin") return read_colmap_binary(path.parent_path());
  if (ext == ".out") {
    fs::path list = path.parent_path() / "list.txt";
    if (!fs::is_regular_file(list, ec)) list = path.parent_path().parent_path() / "list.txt";
    if (!fs::is_regular_file(list, ec))
      throw MissingInput(path.parent_path() / "list.txt", "the Bundler image list is missing (looked beside the .out file and in its parent)");
    return read_bundler(path, list, [&](const std::string& n) { return stored_image_size(images_dir / n); });
  }
  throw DataError(path, "not camera poses jishou reads (a COLMAP model folder, cameras/images .txt/.bin, or a Bundler .out)");
}

void write_colmap_text(const fs::path& dir, const CameraSet& set) {
  std::string cams = fmt::format("# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, "
                                 "PARAMS[]\n# Number of cameras: {}\n", set.cameras.size());
  for (const auto& [id, c] : set.cameras) {
    cams += fmt::format("{} {} {} {}", id, to_string(c.model), c.width, c.height);
    for (double p : c.params) cams += fmt::format(" {:.17g}", p);
    cams += "\n";
  }
  std::string ims = fmt::format("# Image list with two lines of data per image:\n#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, "
                                "CAMERA_ID, NAME\n#   POINTS2D[] as (X, Y, POINT3D_ID)\n# Number of images: {}\n",
                                set.images.size());
  for (const auto& im : set.images) {
    if (im.name.empty() || im.name.find_first_of("\r\n") != std::string::npos || trim(im.name) != im.name)
      throw UsageError(fmt::format("image {}: name '{}' cannot be written to a COLMAP text model", im.id, im.name));
    ims += fmt::format("{} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {} {}\n\n", im.id, im.q.w(), im.q.x(),
                       im.q.y(), im.q.z(), im.t.x(), im.t.y(), im.t.z(), im.camera_id, im.name);
  }
  fs::create_directories(dir);
  write_text_atomic(dir / "cameras.txt", cams);
  write_text_atomic(dir / "images.txt", ims);
}

void write_colmap_binary(const fs::path& dir, const CameraSet& set) {
  auto put = [](std::string& s, const auto& v) { s.append(reinterpret_cast<const char*>(&v), sizeof(v)); };
  std::string cams, ims;
  put(cams, std::uint64_t(set.cameras.size()));
  for (const auto& [id, c] : set.cameras) {
    put(cams, std::int32_t(id));
    put(cams, std::int32_t(c.model));
    put(cams, std::uint64_t(c.width));
    put(cams, std::uint64_t(c.height));
    for (double p : c.params) put(cams, p);
  }
  put(ims, std::uint64_t(set.images.size()));
  for (const auto& im : set.images) {
    if (im.name.empty() || im.name.find('\0') != std::string::npos)
      throw UsageError(fmt::format("image {}: name cannot be written to a COLMAP binary model", im.id));
    put(ims, std::int32_t(im.id));
    for (double v : {im.q.w(), im.q.x(), im.q.y(), im.q.z(), im.t.x(), im.t.y(), im.t.z()}) put(ims, v);
    put(ims, std::int32_t(im.camera_id));
    ims.append(im.name);
    ims.push_back('\0');
    put(ims, std::uint64_t(0));
  }
  fs::create_directories(dir);
  write_text_atomic(dir / "cameras.bin", cams);
  write_text_atomic(dir / "images.bin", ims);
}

}  // namespace jishou
