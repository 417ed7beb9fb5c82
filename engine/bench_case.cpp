#include "engine/bench_case.hpp"

#include <algorithm>
#include <cmath>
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
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(read_file(cj));
    } catch (const nlohmann::json::exception& e) {
      throw DataError(cj, std::string("not valid JSON: ") + e.what());
    }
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

}  // namespace jishou
