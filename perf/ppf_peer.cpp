// OpenCV's ppf_match_3d as the roof stage's peer: see ppf_peer.hpp.
#include "perf/ppf_peer.hpp"

#include <chrono>
#include <fstream>
#include <map>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/surface_matching.hpp>
#include <opencv2/surface_matching/ppf_helpers.hpp>

#include "detection/outcome.hpp"
#include "engine/cloud_io.hpp"
#include "engine/sampling.hpp"
#include "synth/truth.hpp"
#include "synth/truth_scoring.hpp"

namespace jishou {
namespace {

// The template sampled with normals at scale s, as the Nx6 model PPF trains on.
cv::Mat model_points(const Mesh& mesh, double s, const PpfPeerSettings& st) {
  SurfaceSampleSettings ss;
  ss.points = st.template_points;
  const SampleResult r = sample_surface(mesh, ss);
  cv::Mat m(int(r.cloud.points.size()), 6, CV_32F);
  for (int i = 0; i < m.rows; ++i) {
    const Eigen::Vector3d p = s * (r.cloud.origin + r.cloud.points[std::size_t(i)].cast<double>());
    // Turned up, as the scene's are turned towards a viewpoint over the roof (a scan's normals
    // have no sign of their own): both sides of a pair feature then agree.
    const Eigen::Vector3f n = r.cloud.normals[std::size_t(i)].z() < 0 ? Eigen::Vector3f(-r.cloud.normals[std::size_t(i)]) : r.cloud.normals[std::size_t(i)];
    const float row[6] = {float(p.x()), float(p.y()), float(p.z()), n.x(), n.y(), n.z()};
    for (int k = 0; k < 6; ++k) m.at<float>(i, k) = row[k];
  }
  return m;
}

// The cloud's points in the box [lo, hi] (world), relative to `centre`, with normals turned up.
cv::Mat scene_points(const Cloud& cloud, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Eigen::Vector3d& centre,
                     const PpfPeerSettings& st) {
  std::vector<Eigen::Vector3f> near;
  const Eigen::Vector3f l = (lo - cloud.origin).cast<float>(), h = (hi - cloud.origin).cast<float>();
  const Eigen::Vector3f c = (centre - cloud.origin).cast<float>();
  for (const auto& p : cloud.points)
    if ((p.array() >= l.array()).all() && (p.array() <= h.array()).all()) near.push_back(p - c);
  cv::Mat xyz(int(near.size()), 3, CV_32F);
  for (int i = 0; i < xyz.rows; ++i)
    for (int k = 0; k < 3; ++k) xyz.at<float>(i, k) = near[std::size_t(i)][k];
  cv::Mat with_normals;
  if (xyz.rows > st.normal_neighbours)
    cv::ppf_match_3d::computeNormalsPC3d(xyz, with_normals, st.normal_neighbours, true, cv::Vec3f(0, 0, 1000));
  return with_normals;
}

// Template → world of a PPF pose found in the scene taken relative to `centre` and shrunk by 1/s
// (the model at unit scale): world = centre + s · (R p + t).
Eigen::Matrix4d world_pose(const cv::Matx44d& pose, double s, const Eigen::Vector3d& centre) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T(r, c) = s * pose(r, c);
    T(r, 3) = s * pose(r, 3) + centre[r];
  }
  return T;
}

// The world box and centre of the template's box under T (template → world).
std::pair<Eigen::Vector3d, Eigen::Vector3d> world_box(const Mesh& mesh, const Eigen::Matrix4d& T) {
  const auto [mlo, mhi] = mesh.local_bounds();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d v = mesh.origin + Eigen::Vector3d((k & 1) ? mhi.x() : mlo.x(), (k & 2) ? mhi.y() : mlo.y(), (k & 4) ? mhi.z() : mlo.z());
    const Eigen::Vector3d w = T.topLeftCorner<3, 3>() * v + T.col(3).head<3>();
    lo = lo.cwiseMin(w), hi = hi.cwiseMax(w);
  }
  return {lo, hi};
}
Eigen::Vector3d box_centre(const Mesh& mesh, const Eigen::Matrix4d& T) {
  const auto [lo, hi] = mesh.local_bounds();
  const Eigen::Vector3d mid = mesh.origin + 0.5 * (lo + hi).cast<double>();
  return T.topLeftCorner<3, 3>() * mid + T.col(3).head<3>();
}

}  // namespace

struct PpfPeer::Impl {
  const Library& lib;
  PpfPeerSettings st;
  std::map<std::string, Mesh> meshes;
  std::map<std::string, cv::Mat> models;  // unit scale
  std::map<std::string, std::unique_ptr<cv::ppf_match_3d::PPF3DDetector>> detectors;

  void train(const std::string& code, const Entry& e) {
    if (detectors.count(code)) return;
    meshes.emplace(code, load_mesh(lib, e));
    models.emplace(code, model_points(meshes.at(code), 1.0, st));
    auto d = std::make_unique<cv::ppf_match_3d::PPF3DDetector>(st.model_sampling, st.distance_step);
    d->trainModel(models.at(code));
    detectors.emplace(code, std::move(d));
  }
  // The peer's most voted pose of `code` in the crop boxing the true pose `truth` (the scene
  // shrunk by 1/s to the unit-scale model), template → world; none when the crop is too small
  // or nothing is voted.
  std::optional<Eigen::Matrix4d> fit(const std::string& code, const Cloud& cloud, const Eigen::Matrix4d& truth, double s) {
    // The crop a run gives a detection boxing the true component: its box grown by the margins.
    const auto [lo, hi] = world_box(meshes.at(code), truth);
    const double margin = st.crop_margin_fraction * (hi - lo).maxCoeff() + st.crop_margin_m;
    const Eigen::Vector3d centre = 0.5 * (lo + hi);
    cv::Mat scene = scene_points(cloud, lo - Eigen::Vector3d::Constant(margin), hi + Eigen::Vector3d::Constant(margin), centre, st);
    if (scene.rows < 3 * st.normal_neighbours) return std::nullopt;
    cv::Mat xyz = scene.colRange(0, 3);  // a view: the normals stay
    xyz *= 1.0 / s;
    std::vector<cv::ppf_match_3d::Pose3DPtr> poses;
    detectors.at(code)->match(scene, poses, st.scene_sample_step, st.scene_distance);
    if (poses.empty()) return std::nullopt;
    // The most voted pose. OpenCV 4.6's ICP (ppf_match_3d::ICP, its sample's settings) left these
    // crops' poses further off than the vote did (metres off on the dense survey): not used.
    return world_pose(poses.front()->pose, s, centre);
  }
};

PpfPeer::PpfPeer(const Library& lib, PpfPeerSettings st) : impl_(std::make_unique<Impl>(Impl{lib, st, {}, {}, {}})) {}
PpfPeer::~PpfPeer() = default;

PpfPeerResult PpfPeer::building(const std::filesystem::path& dir) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<TruthComponent> truth = read_truth(dir / "truth.json");
  const double s = nlohmann::json::parse(std::ifstream(dir / "truth.json"))["size_grade"].get<double>();
  const Cloud cloud = read_cloud(dir / "scan.ply");
  std::vector<ComponentOutcome> outcomes;
  int near = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const TruthComponent& t = truth[i];
    const Entry* e = impl_->lib.find(t.code);
    if (!e) continue;
    impl_->train(t.code, *e);
    const std::optional<Eigen::Matrix4d> T = impl_->fit(t.code, cloud, t.T, s);
    if (!T) continue;
    ComponentOutcome o;
    o.index = int(i);
    o.detection = fmt::format("t{}", i);
    o.code = t.code;
    o.status = ComponentStatus::placed;
    o.has_pose = true;
    o.T = *T;
    const Mesh& mesh = impl_->meshes.at(t.code);
    near += (box_centre(mesh, *T) - box_centre(mesh, t.T)).norm() <= impl_->st.near_m;
    o.scale = Eigen::Vector3d::Constant(s);
    outcomes.push_back(o);
  }
  const MeshLookup lookup = [&](const std::string& code) -> const Mesh& { return impl_->meshes.at(code); };
  const auto acc = accuracy_against_truth(truth, outcomes, lookup);
  PpfPeerResult r;
  r.truth = int(truth.size());
  r.within_lod300 = acc["placed_within_lod300"].get<int>();
  r.near = near;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace jishou
