#include "synth/range_scan_cases.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <sstream>

#include "engine/cloud_io.hpp"
#include "library/error.hpp"
#include "library/mesh_io.hpp"
#include "library/random.hpp"

namespace jishou {

namespace {

constexpr double kToleranceOfSize = 0.02;  // success: error under 2 % of the bunny's size
constexpr double kScaleRange[2] = {0.8, 1.25};
constexpr double kAnisoHalfRange = 0.12;

// gt_poses.txt: a name line, then 4 rows of the scan → model transform.
std::vector<std::pair<std::string, Eigen::Matrix4d>> read_poses(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw MissingInput(file, "cannot open the true poses");
  std::vector<std::pair<std::string, Eigen::Matrix4d>> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::string name = line;
    Eigen::Matrix4d T;
    for (int r = 0; r < 4; ++r) {
      if (!std::getline(in, line)) throw DataError(file, "pose of " + name + " ends early");
      std::istringstream ss(line);
      for (int k = 0; k < 4; ++k)
        if (!(ss >> T(r, k))) throw DataError(file, "pose of " + name + " has a bad row");
    }
    out.emplace_back(name, T);
  }
  return out;
}

}  // namespace

std::vector<RangeScanCase> bunny_range_cases(const std::filesystem::path& dir) {
  const Mesh bunny = read_mesh(dir / "reference" / "bun_zipper_res3.ply");
  const auto [blo, bhi] = bunny.local_bounds();
  const double size = double((bhi - blo).maxCoeff());
  std::vector<RangeScanCase> out;
  CounterRng rng(2026, 0);
  for (const auto& [name, T_scan_model] : read_poses(dir / "gt_poses.txt")) {
    const Cloud raw = read_cloud(dir / name);
    for (int aniso = 0; aniso < 2; ++aniso) {
      // Known similarity, applied along the template (model) axes: scan' = c·Q·(M⁻¹·diag(s)·M·p) + u,
      // M = scan → model; the truth is then template → scan' = [c·Q·M⁻¹·diag(s), u].
      const double c = std::exp(std::log(kScaleRange[0]) + (std::log(kScaleRange[1]) - std::log(kScaleRange[0])) * rng.uniform());
      Eigen::Vector3d s = Eigen::Vector3d::Ones();
      if (aniso)
        for (int j = 0; j < 3; ++j) s(j) = 1 + kAnisoHalfRange * (2 * rng.uniform() - 1);
      // The axis before the angle, each triple z first (draw_zyx).
      const Eigen::Vector3d axis = Eigen::Vector3d(draw_zyx([&] { return rng.normal(); }).data()).normalized();
      const Eigen::Matrix3d Q = Eigen::AngleAxisd(2 * M_PI * rng.uniform(), axis).toRotationMatrix();
      const auto d = draw_zyx([&] { return rng.uniform(); });
      const Eigen::Vector3d u(d[0] * 10, d[1] * 10, d[2] * 2);
      const Eigen::Matrix4d M = T_scan_model, Mi = M.inverse();
      Eigen::Matrix4d A = Eigen::Matrix4d::Identity();
      A.topLeftCorner<3, 3>() = c * Q;
      A.topRightCorner<3, 1>() = u;
      Eigen::Matrix4d S = Eigen::Matrix4d::Identity();
      S.topLeftCorner<3, 3>() = s.asDiagonal();
      const Eigen::Matrix4d move = A * Mi * S * M;
      RangeScanCase rc;
      rc.anisotropic = aniso;
      rc.scale = c;
      rc.c.name = name + (aniso ? "-aniso" : "-iso");
      rc.c.dir = dir;
      rc.c.templ = bunny;
      rc.c.tolerance_m = kToleranceOfSize * size;
      rc.c.truth = A * Mi * S;  // template (model frame) → moved scan
      rc.c.scan.origin = move.topRightCorner<3, 1>();
      for (std::size_t i = 0; i < raw.size(); ++i)
        rc.c.scan.points.push_back((move.topLeftCorner<3, 3>() * raw.point(i)).cast<float>());
      out.push_back(std::move(rc));
    }
  }
  return out;
}

}  // namespace jishou
