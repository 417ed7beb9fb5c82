// JSON files and values shared by every room: a file read whole and parsed (errors name the file),
// and a 4×4 matrix as JSON rows.
#pragma once
#include <Eigen/Core>
#include <filesystem>

#include <nlohmann/json.hpp>

namespace jishou {

// MissingInput when the file cannot be opened; DataError naming it ("not valid JSON: …").
nlohmann::json read_json_file(const std::filesystem::path& file);
// The same, keys kept in file order.
nlohmann::ordered_json read_ordered_json_file(const std::filesystem::path& file);

// 4 rows of 4 numbers (doubles written exactly: nlohmann prints the shortest round-trip form).
nlohmann::json matrix_json(const Eigen::Matrix4d& T);

}  // namespace jishou
