// A detector model manifest (JSON): which files make the model, their SHA-256, its classes and
// input size, its thresholds. Paths are relative to the manifest's folder.
//   {"name": "ridge-beasts-yolov3",
//    "cfg": "yolov3-ridge.cfg", "weights": "yolov3-ridge.weights",      (Darknet)  or
//    "onnx": "ridge.onnx", "heads": [{"stride": 32, "anchors": [[116, 90], [156, 198], [373, 326]]}, ...],
//    "sha256": {"cfg": "64 hex digits", "weights": "..."},                (optional, per file)
//    "classes": ["xianren", "long", ...]   or   "classes_file": "classes.txt",
//    "input_size": 416 (or [width, height]), "conf_threshold": 0.25, "nms_threshold": 0.45}
#pragma once
#include <array>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace jishou {

// One raw output head of an ONNX export ([1, A·(5+C), H, W]): the input stride it predicts at
// (input size / H) and its anchors (width, height) in network-input pixels.
struct OnnxHead {
  int stride = 0;
  std::vector<std::array<float, 2>> anchors;
};

struct ModelManifest {
  std::filesystem::path file;           // the manifest itself
  std::string name;
  std::filesystem::path cfg, weights;   // Darknet model (both set), resolved against the manifest's folder
  std::filesystem::path onnx;           // or an ONNX model
  std::vector<OnnxHead> heads;          // ONNX raw heads, one per output (required for ONNX)
  std::map<std::string, std::string> sha256;  // "cfg" / "weights" / "onnx" → 64 lower-case hex digits
  std::vector<std::string> classes;     // detector class labels (library/catalogue.hpp), model order
  int input_width = 0, input_height = 0;  // 0: the cfg's [net] size (required for ONNX)
  double conf_threshold = 0.25;         // a box is kept when its best score is above this
  double nms_threshold = 0.45;          // same-class boxes overlapping more than this IoU are suppressed

  bool is_onnx() const { return !onnx.empty(); }
};

// Parses a manifest; DataError naming `source` and the key for unknown keys, unknown class labels,
// missing or conflicting model files, bad hashes, sizes or thresholds. Paths join `base_dir`.
ModelManifest parse_model_manifest(const nlohmann::json& j, const std::string& source,
                                   const std::filesystem::path& base_dir);
ModelManifest read_model_manifest(const std::filesystem::path& file);  // MissingInput when absent

// Checks each file the manifest gives a SHA-256 for: DataError "FILE: SHA-256 is X, MANIFEST says Y".
void verify_model_files(const ModelManifest& m);

// Detector class labels from a classes file: one class per non-blank line not starting with '#',
// an optional leading index (which must count 0, 1, ...), then the label or its hanzi (a Darknet
// .names file or shared/data/ridge-beast-annotations/classes.txt). DataError "FILE:LINE: ..." for
// a label that is not one of detector_classes(), a repeat, or an index out of order.
std::vector<std::string> read_class_file(const std::filesystem::path& file);
// Checks labels (or hanzi, turned into labels) against detector_classes(); DataError naming `source`.
std::vector<std::string> detector_labels(const std::vector<std::string>& names, const std::string& source);

}  // namespace jishou
