#include "engine/bench_case.hpp"
#include "library/json_io.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "engine/cloud_io.hpp"
#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "library/mesh_io.hpp"

namespace jishou {
namespace fs = std::filesystem;

std::vector<fs::path> list_bench_cases(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw MissingInput(dir, "no such folder of benchmark cases");
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_directory() && fs::exists(e.path() / "template.ply") && fs::exists(e.path() / "scan.ply"))
      out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

BenchCase load_bench_case(const fs::path& dir) {
  BenchCase c;
  c.dir = dir;
  c.name = dir.filename().string();
  c.templ = read_mesh(dir / "template.ply");
  c.scan = read_cloud(dir / "scan.ply");
  const fs::path cj = dir / "case.json";
  if (fs::exists(cj)) {
    nlohmann::json j = read_json_file(cj);
    if (j.contains("tolerance_m")) {
      if (!j["tolerance_m"].is_number() || !(j["tolerance_m"].get<double>() > 0))
        throw DataError(cj, "tolerance_m must be a positive number");
      c.tolerance_m = j["tolerance_m"].get<double>();
    }
    if (j.contains("truth") && j["truth"].contains("T")) {
      const auto& T = j["truth"]["T"];
      if (!T.is_array() || T.size() != 4) throw DataError(cj, "truth.T must be a 4x4 array");
      Eigen::Matrix4d M;
      for (int r = 0; r < 4; ++r) {
        if (!T[r].is_array() || T[r].size() != 4) throw DataError(cj, "truth.T must be a 4x4 array");
        for (int k = 0; k < 4; ++k) M(r, k) = T[r][k].get<double>();
      }
      c.truth = M;
    }
    if (j.contains("region")) {
      const auto& g = j["region"];
      const auto vec = [&](const char* key) {
        if (!g.is_object() || !g.contains(key) || !g[key].is_array() || g[key].size() != 3)
          throw DataError(cj, fmt::format("region.{} must be an array of 3 numbers", key));
        Eigen::Vector3d v;
        for (int k = 0; k < 3; ++k) {
          if (!g[key][k].is_number()) throw DataError(cj, fmt::format("region.{} must be an array of 3 numbers", key));
          v(k) = g[key][k].get<double>();
        }
        return v;
      };
      c.region = std::pair{vec("min"), vec("max")};
      if ((c.region->second.array() < c.region->first.array()).any()) throw DataError(cj, "region.max is below region.min");
    }
  }
  return c;
}

double bench_error_m(const Mesh& templ, const Eigen::Matrix4d& T_est, const Eigen::Matrix4d& T_true) {
  if (templ.vertices.empty()) return 0.0;
  double s = 0;
  const Eigen::Matrix4d D = T_est - T_true;
  for (std::size_t i = 0; i < templ.vertices.size(); ++i) {
    const Eigen::Vector3d v = templ.vertex(i);
    s += (D.topLeftCorner<3, 3>() * v + D.topRightCorner<3, 1>()).squaredNorm();
  }
  return std::sqrt(s / double(templ.vertices.size()));
}

namespace {
// A = R·diag(s): s_i = |column i|, R the nearest rotation to A·diag(1/s) (polar part by SVD).
std::pair<Eigen::Matrix3d, Eigen::Vector3d> rotation_and_scale(const Eigen::Matrix4d& T) {
  const Eigen::Matrix3d A = T.topLeftCorner<3, 3>();
  const Eigen::Vector3d s = A.colwise().norm().transpose();
  const Eigen::Matrix3d M = A * s.cwiseInverse().asDiagonal();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0) {  // a mirrored estimate: the nearest proper rotation
    Eigen::Matrix3d U = svd.matrixU();
    U.col(2) *= -1;
    R = U * svd.matrixV().transpose();
  }
  return {R, s};
}
}  // namespace

PoseDifference compare_poses(const Mesh& templ, const Eigen::Matrix4d& T_est, const Eigen::Matrix4d& T_true) {
  PoseDifference d;
  const auto [Re, se] = rotation_and_scale(T_est);
  const auto [Rt, st] = rotation_and_scale(T_true);
  // θ from atan2(sin, cos): acos of the trace alone loses half the digits near θ = 0.
  const Eigen::Matrix3d Q = Re * Rt.transpose();
  const double sin_t = 0.5 * Eigen::Vector3d(Q(2, 1) - Q(1, 2), Q(0, 2) - Q(2, 0), Q(1, 0) - Q(0, 1)).norm();
  const double cos_t = (Q.trace() - 1) / 2;
  d.angle_deg = std::atan2(sin_t, cos_t) * 180.0 / std::numbers::pi;
  d.scale_ratio = se.cwiseQuotient(st);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < templ.vertices.size(); ++i) centroid += templ.vertex(i);
  if (!templ.vertices.empty()) centroid /= double(templ.vertices.size());
  const Eigen::Matrix4d D = T_est - T_true;
  d.centroid_shift_m = (D.topLeftCorner<3, 3>() * centroid + D.topRightCorner<3, 1>()).norm();
  return d;
}

}  // namespace jishou
