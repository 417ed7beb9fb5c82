// Registration benchmark cases in the format of shared/bench/FORMAT.md: a folder with
// template.ply (mesh), scan.ply (cloud) and case.json (tolerance_m; truth used only for scoring).
#pragma once
#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "engine/cloud.hpp"
#include "library/mesh.hpp"

namespace jishou {

struct BenchCase {
  std::string name;                       // folder name
  std::filesystem::path dir;
  Mesh templ;                             // template.ply
  Cloud scan;                             // scan.ply
  double tolerance_m = 0.02;              // case.json tolerance_m (0.02 when absent)
  std::optional<Eigen::Matrix4d> truth;   // case.json truth.T, for scoring only
  // case.json "region" {"min", "max"} (a jishou extension of FORMAT.md): the detection's box
  // (full coordinates) a run would give as location prior; cases cut from buildings carry it.
  std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>> region;
};

// Case folders under `dir` (those holding template.ply and scan.ply), sorted by name.
std::vector<std::filesystem::path> list_bench_cases(const std::filesystem::path& dir);

// Loads one case; throws DataError/MissingInput naming the file on bad content.
BenchCase load_bench_case(const std::filesystem::path& dir);

// FORMAT.md's error: sqrt(mean over template vertices of |T_est·v − T_true·v|²), in double.
double bench_error_m(const Mesh& templ, const Eigen::Matrix4d& T_est, const Eigen::Matrix4d& T_true);

// How an estimated pose differs from the true one, both T = [R·diag(s) | t] (template → world):
// the rotation angle of R_est·R_trueᵀ, the distance between where each puts the template's vertex
// centroid, and s_est / s_true per template axis.
struct PoseDifference {
  double angle_deg = 0;
  double centroid_shift_m = 0;
  Eigen::Vector3d scale_ratio = Eigen::Vector3d::Ones();
};
PoseDifference compare_poses(const Mesh& templ, const Eigen::Matrix4d& T_est, const Eigen::Matrix4d& T_true);

}  // namespace jishou
