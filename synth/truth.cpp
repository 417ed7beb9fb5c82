#include "synth/truth.hpp"
#include "library/json_io.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "library/atomic_file.hpp"
#include "library/error.hpp"

namespace jishou {
namespace fs = std::filesystem;

std::vector<TruthComponent> read_truth(const fs::path& file) {
  nlohmann::json j = read_json_file(file);
  if (!j.is_object() || !j.contains("components") || !j["components"].is_array())
    throw DataError(file, "expected an object with a 'components' array");
  std::vector<TruthComponent> out;
  std::size_t i = 0;
  for (const auto& c : j["components"]) {
    const std::string where = fmt::format("component {}", i++);
    if (!c.is_object() || !c.contains("code") || !c["code"].is_string() || !c.contains("T"))
      throw DataError(file, where + ": needs 'code' and 'T'");
    TruthComponent t;
    t.code = c["code"].get<std::string>();
    if (c.contains("class") && c["class"].is_string()) t.cls = c["class"].get<std::string>();
    const auto& T = c["T"];
    if (!T.is_array() || T.size() != 4) throw DataError(file, where + ": 'T' must be 4 rows of 4 numbers");
    for (int r = 0; r < 4; ++r) {
      const auto& row = T[std::size_t(r)];
      if (!row.is_array() || row.size() != 4) throw DataError(file, where + ": 'T' must be 4 rows of 4 numbers");
      for (int k = 0; k < 4; ++k) {
        if (!row[std::size_t(k)].is_number()) throw DataError(file, where + ": 'T' must be 4 rows of 4 numbers");
        t.T(r, k) = row[std::size_t(k)].get<double>();
        if (!std::isfinite(t.T(r, k))) throw DataError(file, where + ": 'T' not finite");
      }
    }
    out.push_back(t);
  }
  return out;
}

}  // namespace jishou
