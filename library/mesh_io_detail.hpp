// Internals of mesh_io*.cpp (not part of the public API): the raw mesh every format parser
// returns, the common cleaning step, and small text-parsing helpers.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "library/mesh_io.hpp"
#include "library/text_scan.hpp"

namespace jishou::mesh_io_detail {

// A mesh as parsed: positions in double relative to `origin`, triangles with unchecked indices.
struct RawMesh {
  std::vector<Eigen::Vector3d> positions;
  std::vector<std::array<std::int64_t, 3>> triangles;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  bool origin_given = false;            // false: finish_mesh chooses the origin
  std::size_t predropped_bad_index = 0; // triangles the parser already dropped (bad indices)
};

// Cleans `raw` into a Mesh (see read_mesh for the rules) and fills `info` (format not touched).
// Throws DataError(name, ...) when no triangle is left.
Mesh finish_mesh(RawMesh&& raw, const std::string& name, MeshFileInfo* info);

// Format parsers; all throw DataError(name, problem). `format_out` receives the variant.
RawMesh parse_stl(std::string_view bytes, const std::string& name, std::string* format_out);
RawMesh parse_off(std::string_view bytes, const std::string& name);
RawMesh parse_obj(const std::string& bytes, const std::string& name);
// `base_dir` null: external buffer files are refused (bytes from memory).
RawMesh parse_gltf(const std::string& bytes, const std::string& name, bool binary,
                   const std::filesystem::path* base_dir);

// Splits text into lines ending in "\n", "\r\n" or "\r"; counts lines from 1.
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) {}
  // Next line without its terminator; false at the end of the text.
  bool next(std::string_view& line);
  std::size_t line_number() const { return line_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  std::size_t line_ = 0;
};

// Word splitting and decimal numbers: the readers' shared helpers (library/text_scan.hpp).
using text::NumberStatus;
using text::parse_double;
using text::split_words;

// What is wrong with a coordinate token ("number 'x' is out of range", "expected a number, found
// 'x'"), or "" when `value` holds it: mesh readers refuse out-of-range numbers.
std::string number_problem(std::string_view token, double& value);

// Whole-token integer in [-2^62, 2^62].
bool parse_int(std::string_view token, std::int64_t& value);

// "line N: " prefix for messages.
std::string at_line(std::size_t line);

}  // namespace jishou::mesh_io_detail
