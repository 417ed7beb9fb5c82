// truth.json of a synthetic building (synth/synth.hpp writes it): the true components.
#pragma once
#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

namespace jishou {

// A truth.json component: its code, class and T (template → world, full coordinates).
struct TruthComponent {
  std::string code;
  std::string cls;
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
};
// DataError naming the file and the component on a malformed entry.
std::vector<TruthComponent> read_truth(const std::filesystem::path& file);

}  // namespace jishou
