// Camera poses of a photo set: COLMAP models (text and binary) and Bundler v0.3 files, read into
// one form (COLMAP's): intrinsics per camera, and per image a world→camera rotation and
// translation, x_cam = R·X_world + t, camera looking down +z, image x right and y down, the centre
// of the top-left pixel at (0.5, 0.5). World coordinates are full survey coordinates (double).
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace jishou {

// The COLMAP camera models read: SIMPLE_PINHOLE (f cx cy), PINHOLE (fx fy cx cy), SIMPLE_RADIAL
// (f cx cy k), RADIAL (f cx cy k1 k2), OPENCV (fx fy cx cy k1 k2 p1 p2). COLMAP's model ids 0..4.
enum class CameraModel { simple_pinhole = 0, pinhole = 1, simple_radial = 2, radial = 3, opencv = 4 };
const char* to_string(CameraModel m);
// The model of a COLMAP name or id; DataError-ready message in `why` for the others (named).
std::optional<CameraModel> camera_model_from_name(const std::string& name, std::string& why);
std::optional<CameraModel> camera_model_from_id(int id, std::string& why);
int camera_param_count(CameraModel m);

struct Camera {
  int id = 0;
  CameraModel model = CameraModel::pinhole;
  int width = 0, height = 0;    // pixels
  std::vector<double> params;   // COLMAP order for the model (camera_param_count)
  double fx() const;
  double fy() const;
  double cx() const;
  double cy() const;
  // Normalised image coordinates (x/z, y/z) → pixel coordinates, with the model's distortion.
  Eigen::Vector2d to_pixel(const Eigen::Vector2d& normalised) const;
};

struct ImagePose {
  int id = 0;
  std::string name;             // file name relative to the images folder (may contain spaces)
  int camera_id = 0;
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // world→camera rotation (qw qx qy qz)
  Eigen::Vector3d t = Eigen::Vector3d::Zero();            // world→camera translation
  Eigen::Matrix3d R() const { return q.normalized().toRotationMatrix(); }
  Eigen::Vector3d centre() const { return -(R().transpose() * t); }  // camera centre, world
};

struct CameraSet {
  std::map<int, Camera> cameras;  // by COLMAP camera id (ids need not be contiguous)
  std::vector<ImagePose> images;  // in the file's order
  const Camera& camera_of(const ImagePose& im) const;  // DataError when the id is unknown
  const ImagePose* find(const std::string& name) const;
};

// A world point seen by one image: pixel position, depth along the optical axis (> 0 in front).
struct Projection {
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  double depth = 0;
};
// Projects a world point; nullopt behind the camera (depth ≤ 1e-9).
std::optional<Projection> project(const Camera& cam, const ImagePose& im, const Eigen::Vector3d& world);

// COLMAP text model: DIR/cameras.txt and DIR/images.txt (the images.txt line after each image is
// its POINTS2D line, read and ignored; names keep their spaces). DataError naming file and line.
CameraSet read_colmap_text(const std::filesystem::path& dir);
// COLMAP binary model: DIR/cameras.bin and DIR/images.bin (little-endian, COLMAP's layout).
CameraSet read_colmap_binary(const std::filesystem::path& dir);
// Bundler v0.3: `bundle.out` (cameras: f k1 k2, R, t; camera looks down −z, y up, image origin at
// the image centre) and its image list (one name per line, optionally followed by more fields).
// `image_size(name)` gives each image's stored width and height (cameras with f = 0 are skipped).
// Converted to COLMAP RADIAL cameras (f, w/2, h/2, k1, k2) and COLMAP poses.
CameraSet read_bundler(const std::filesystem::path& out_file, const std::filesystem::path& list_file,
                       const std::function<std::pair<int, int>(const std::string& name)>& image_size);
// Whichever `path` is: a COLMAP model folder (text preferred over binary when both are there), a
// COLMAP cameras/images file (its folder), or a Bundler .out file (the list `list.txt` beside it
// or in its parent folder); image sizes for Bundler come from `images_dir`.
CameraSet read_cameras(const std::filesystem::path& path, const std::filesystem::path& images_dir);

// Writes DIR/cameras.txt and DIR/images.txt (empty POINTS2D lines), atomically, 17 significant digits.
void write_colmap_text(const std::filesystem::path& dir, const CameraSet& set);
// Writes DIR/cameras.bin and DIR/images.bin (no 2D points), atomically.
void write_colmap_binary(const std::filesystem::path& dir, const CameraSet& set);

// Width and height of an image file as stored (OpenImageIO header), ignoring any EXIF
// orientation, as COLMAP does. MissingInput when absent, DataError when not an image.
std::pair<int, int> stored_image_size(const std::filesystem::path& file);

}  // namespace jishou
