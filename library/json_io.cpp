#include "library/json_io.hpp"

#include "library/atomic_file.hpp"
#include "library/error.hpp"

namespace jishou {

namespace {
template <typename Json>
Json parse_file(const std::filesystem::path& file) {
  const std::string text = read_file(file);
  try {
    return Json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw DataError(file, std::string("not valid JSON: ") + e.what());
  }
}
}  // namespace

nlohmann::json read_json_file(const std::filesystem::path& file) { return parse_file<nlohmann::json>(file); }

nlohmann::ordered_json read_ordered_json_file(const std::filesystem::path& file) {
  return parse_file<nlohmann::ordered_json>(file);
}

nlohmann::json matrix_json(const Eigen::Matrix4d& T) {
  nlohmann::json a = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) a.push_back({T(r, 0), T(r, 1), T(r, 2), T(r, 3)});
  return a;
}

}  // namespace jishou
