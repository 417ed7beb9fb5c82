#include "detection/model_manifest.hpp"
#include "library/json_io.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "library/atomic_file.hpp"
#include "library/catalogue.hpp"
#include "library/error.hpp"
#include "library/sha256.hpp"
#include "library/text_scan.hpp"

namespace jishou {
namespace fs = std::filesystem;

namespace {

std::string known_labels() {
  std::string s;
  for (const auto& c : detector_classes()) {
    if (!s.empty()) s += ' ';
    s += c.label;
  }
  return s;
}

// The label of a detector class named by its label or hanzi; empty when neither.
std::string label_for(std::string_view name) {
  for (const auto& c : detector_classes())
    if (name == c.label || name == c.hanzi) return c.label;
  return "";
}

const std::string& string_at(const nlohmann::json& j, const char* key, const std::string& source) {
  if (!j[key].is_string() || j[key].get_ref<const std::string&>().empty())
    throw DataError(source + ": " + fmt::format("'{}' must be a non-empty string", key));
  return j[key].get_ref<const std::string&>();
}

int positive_int(const nlohmann::json& v, const std::string& source, const std::string& where) {
  if (!v.is_number_integer() || v.get<std::int64_t>() < 1 || v.get<std::int64_t>() > 100000)
    throw DataError(source + ": " + fmt::format("{} must be an integer in [1, 100000]", where));
  return v.get<int>();
}

double unit(const nlohmann::json& v, const std::string& source, const char* key) {
  if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < 0 || v.get<double>() > 1)
    throw DataError(source + ": " + fmt::format("'{}' must be a number in [0, 1]", key));
  return v.get<double>();
}

fs::path resolve(const fs::path& base, const std::string& rel) {
  const fs::path p(rel);
  return p.is_absolute() ? p : base / p;
}

}  // namespace

std::vector<std::string> detector_labels(const std::vector<std::string>& names, const std::string& source) {
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (const auto& n : names) {
    const std::string label = label_for(n);
    if (label.empty())
      throw DataError(source + ": " + fmt::format("'{}' is not a detector class label (known: {})",
                                                  text::printable(n), known_labels()));
    if (!seen.insert(label).second) throw DataError(source + ": " + fmt::format("class '{}' is listed twice", label));
    out.push_back(label);
  }
  if (out.empty()) throw DataError(source + ": no classes");
  return out;
}

std::vector<std::string> read_class_file(const fs::path& file) {
  std::istringstream in(read_file(file));
  std::vector<std::string> out;
  std::set<std::string> seen;
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    const auto words = text::split_words(line);
    if (words.empty() || words[0].front() == '#') continue;
    auto where = [&] { return fmt::format("{}:{}", file.string(), line_no); };
    std::size_t w = 0;
    if (std::all_of(words[0].begin(), words[0].end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); })) {
      if (words[0] != std::to_string(out.size()))
        throw DataError(where() + ": " + fmt::format("index {} out of order (expected {})", words[0], out.size()));
      if (words.size() < 2) throw DataError(where() + ": an index without a class label");
      w = 1;
    }
    const std::string label = label_for(words[w]);
    if (label.empty())
      throw DataError(where() + ": " + fmt::format("'{}' is not a detector class label or hanzi (known: {})",
                                                   text::printable(words[w]), known_labels()));
    if (!seen.insert(label).second) throw DataError(where() + ": " + fmt::format("class '{}' is listed twice", label));
    out.push_back(label);
  }
  if (out.empty()) throw DataError(file, "no class labels in the file");
  return out;
}

ModelManifest parse_model_manifest(const nlohmann::json& j, const std::string& source, const fs::path& base_dir) {
  if (!j.is_object()) throw DataError(source + ": a model manifest must be a JSON object");
  static const std::set<std::string> known = {"name",    "cfg",         "weights",        "onnx",
                                              "heads",   "sha256",      "classes",        "classes_file",
                                              "input_size", "conf_threshold", "nms_threshold", "description"};
  for (const auto& [k, v] : j.items()) {
    (void)v;
    if (!known.count(k))
      throw DataError(source + ": " + fmt::format("unknown key '{}' (known: name description cfg weights onnx heads "
                                                  "sha256 classes classes_file input_size conf_threshold "
                                                  "nms_threshold)",
                                                  text::printable(k)));
  }
  ModelManifest m;
  m.file = source;
  if (j.contains("name")) m.name = string_at(j, "name", source);
  if (j.contains("description") && !j["description"].is_string())
    throw DataError(source + ": 'description' must be a string");
  const bool darknet = j.contains("cfg") || j.contains("weights");
  if (darknet && j.contains("onnx")) throw DataError(source + ": give either 'cfg' + 'weights' or 'onnx', not both");
  if (darknet) {
    if (!j.contains("cfg") || !j.contains("weights"))
      throw DataError(source + ": a Darknet model needs both 'cfg' and 'weights'");
    m.cfg = resolve(base_dir, string_at(j, "cfg", source));
    m.weights = resolve(base_dir, string_at(j, "weights", source));
    if (j.contains("heads")) throw DataError(source + ": 'heads' is for ONNX models (a cfg gives its own anchors)");
  } else if (j.contains("onnx")) {
    m.onnx = resolve(base_dir, string_at(j, "onnx", source));
  } else {
    throw DataError(source + ": no model: give 'cfg' + 'weights' (Darknet) or 'onnx'");
  }

  if (j.contains("heads")) {
    if (!j["heads"].is_array() || j["heads"].empty())
      throw DataError(source + ": 'heads' must be a non-empty array of {\"stride\", \"anchors\"}");
    std::set<int> strides;
    for (std::size_t h = 0; h < j["heads"].size(); ++h) {
      const auto& e = j["heads"][h];
      const std::string where = fmt::format("heads[{}]", h);
      if (!e.is_object() || e.size() != 2 || !e.contains("stride") || !e.contains("anchors"))
        throw DataError(source + ": " + where + " must be {\"stride\": S, \"anchors\": [[w, h], ...]}");
      OnnxHead head;
      head.stride = positive_int(e["stride"], source, where + " stride");
      if (!strides.insert(head.stride).second)
        throw DataError(source + ": " + fmt::format("{}: stride {} is given twice", where, head.stride));
      if (!e["anchors"].is_array() || e["anchors"].empty())
        throw DataError(source + ": " + where + " anchors must be a non-empty array of [w, h]");
      for (const auto& a : e["anchors"]) {
        if (!a.is_array() || a.size() != 2 || !a[0].is_number() || !a[1].is_number() || !(a[0].get<double>() > 0) ||
            !(a[1].get<double>() > 0) || !std::isfinite(a[0].get<double>()) || !std::isfinite(a[1].get<double>()))
          throw DataError(source + ": " + where + " anchors must be [w, h] pairs of positive numbers (pixels)");
        head.anchors.push_back({a[0].get<float>(), a[1].get<float>()});
      }
      m.heads.push_back(std::move(head));
    }
  }

  if (j.contains("sha256")) {
    if (!j["sha256"].is_object()) throw DataError(source + ": 'sha256' must be an object {\"cfg\": \"hex\", ...}");
    for (const auto& [role, v] : j["sha256"].items()) {
      const bool present = (role == "cfg" && !m.cfg.empty()) || (role == "weights" && !m.weights.empty()) ||
                           (role == "onnx" && !m.onnx.empty());
      if (!present)
        throw DataError(source + ": " + fmt::format("sha256 of '{}': the manifest has no such model file",
                                                    text::printable(role)));
      std::string hex = v.is_string() ? v.get<std::string>() : std::string();
      for (char& c : hex) c = char(std::tolower(static_cast<unsigned char>(c)));
      if (hex.size() != 64 || !std::all_of(hex.begin(), hex.end(), [](char c) { return std::isxdigit(static_cast<unsigned char>(c)); }))
        throw DataError(source + ": " + fmt::format("sha256 of '{}' must be 64 hex digits", role));
      m.sha256[role] = hex;
    }
  }

  if (j.contains("classes") == j.contains("classes_file"))
    throw DataError(source + ": give the classes as 'classes' (labels) or 'classes_file', exactly one of them");
  if (j.contains("classes")) {
    if (!j["classes"].is_array()) throw DataError(source + ": 'classes' must be an array of class labels");
    std::vector<std::string> names;
    for (const auto& c : j["classes"]) {
      if (!c.is_string()) throw DataError(source + ": 'classes' entries must be strings");
      names.push_back(c.get<std::string>());
    }
    m.classes = detector_labels(names, source + ": classes");
  } else {
    m.classes = read_class_file(resolve(base_dir, string_at(j, "classes_file", source)));
  }

  if (j.contains("input_size")) {
    const auto& s = j["input_size"];
    if (s.is_array()) {
      if (s.size() != 2) throw DataError(source + ": 'input_size' must be N or [width, height]");
      m.input_width = positive_int(s[0], source, "'input_size' width");
      m.input_height = positive_int(s[1], source, "'input_size' height");
    } else {
      m.input_width = m.input_height = positive_int(s, source, "'input_size'");
    }
  } else if (m.is_onnx()) {
    throw DataError(source + ": an ONNX model needs 'input_size'");
  }
  if (m.is_onnx() && m.heads.empty())
    throw DataError(source + ": an ONNX model needs 'heads' (stride and anchors of each raw output head)");
  if (j.contains("conf_threshold")) m.conf_threshold = unit(j["conf_threshold"], source, "conf_threshold");
  if (j.contains("nms_threshold")) m.nms_threshold = unit(j["nms_threshold"], source, "nms_threshold");
  return m;
}

ModelManifest read_model_manifest(const fs::path& file) {
  nlohmann::json j = read_json_file(file);
  return parse_model_manifest(j, file.string(), file.has_parent_path() ? file.parent_path() : fs::path("."));
}

void verify_model_files(const ModelManifest& m) {
  for (const auto& [role, expected] : m.sha256) {
    const fs::path& p = role == "cfg" ? m.cfg : role == "weights" ? m.weights : m.onnx;
    if (!fs::exists(p)) throw MissingInput(p, fmt::format("no such file (the {} of {})", role, m.file.string()));
    const std::string actual = sha256_file_hex(p);
    if (actual != expected)
      throw DataError(p, fmt::format("SHA-256 is {}, {} says {} (wrong or changed {} file)", actual, m.file.string(),
                                     expected, role));
  }
}

}  // namespace jishou
