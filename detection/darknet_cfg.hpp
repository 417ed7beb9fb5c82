// Darknet network configs (.cfg) and weights (.weights), checked before OpenCV sees them: the cfg
// parser walks the layers' channels and sizes the way OpenCV 4.6's reader does and counts the
// floats the weights file must hold; the weights check catches Git LFS pointers and wrong sizes
// (OpenCV silently accepts a truncated file). Fixture weights for tests: synth/darknet_fixture.hpp.
#pragma once
#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace jishou {

// One `key = value` line of a cfg section (whitespace removed, as Darknet and OpenCV do).
struct CfgOption {
  std::string key, value;
  int line = 0;
};

// One [section] of a cfg with its options in file order.
struct CfgSection {
  std::string type;  // "net", "convolutional", ...
  int line = 0;      // line of the [section] header
  std::vector<CfgOption> options;
};

// A layer after the walk (every section after [net]; index 0 is the first of them).
struct DarknetLayer {
  std::string type;
  int line = 0;
  int in_channels = 0;
  int channels = 0, height = 0, width = 0;  // output shape at the walked input size
  std::uint64_t weights = 0;                // floats this layer reads from the weights file
  bool batch_normalize = false;             // convolutional: biases followed by BN scales, means, variances
};

// A [yolo] head (or the [region] head of YOLOv2): its masked anchors and the grid it predicts on.
struct YoloHead {
  int layer = 0;
  int classes = 0;
  bool region = false;                       // YOLOv2 [region]: anchors in grid cells, not pixels
  std::vector<std::array<float, 2>> anchors; // (width, height) of each anchor this head uses
  int grid_height = 0, grid_width = 0;
  int rows() const { return grid_height * grid_width * int(anchors.size()); }  // OpenCV's output rows
};

struct DarknetCfg {
  std::string source;  // file name used in messages
  int width = 416, height = 416, channels = 3;  // [net] input (walked size)
  std::vector<CfgSection> sections;             // [net] first
  std::vector<DarknetLayer> layers;
  std::vector<YoloHead> heads;                  // in cfg order
  int classes = 0;                              // class count of the heads (all agree)
  std::uint64_t weight_count = 0;               // floats after the header
};

// Parses and walks a cfg; DataError "SOURCE:LINE: problem" for a missing or misplaced [net],
// unknown sections, bad values, repeated keys, routes or shortcuts to missing layers, channel
// counts that do not fit a [yolo] head, sizes that do not join, activations OpenCV 4.6 lacks.
DarknetCfg parse_darknet_cfg(std::string_view text, const std::string& source);
DarknetCfg read_darknet_cfg(const std::filesystem::path& file);  // MissingInput when absent
// The same network walked at another input size (both > 0); DataError when the size does not
// fit it (a route or shortcut joining different grids, a layer shrinking to nothing).
DarknetCfg darknet_cfg_at_size(const DarknetCfg& cfg, int width, int height);

// The cfg text for another class count: each head's `classes` and the `filters` of the
// convolution before it (anchors × (classes + 5)) rewritten in place, every other line kept
// (e.g. a 14-class ridge-beast network from the 80-class COCO yolov3-tiny.cfg). DataError as parse.
std::string retarget_darknet_cfg(std::string_view text, const std::string& source, int classes);

// The header of a weights file: version, images seen; 20 bytes (uint64 seen) from version 0.2 on, else 16.
struct DarknetHeader {
  std::int32_t major = 0, minor = 2, revision = 0;
  std::uint64_t seen = 0;
  int bytes = 20;
};
// DataError naming the file when it is a Git LFS or git-annex pointer instead of the model file
// (what a checkout without `git lfs pull` holds); MissingInput when absent. Returns its size.
std::uintmax_t check_not_pointer_file(const std::filesystem::path& file);
// Checks a weights file against a cfg before OpenCV reads it: MissingInput when absent;
// DataError naming the file for a Git LFS or git-annex pointer, a header OpenCV cannot read,
// or a size other than header + 4 × weight_count (expected and actual bytes, floats short or over).
DarknetHeader check_darknet_weights(const DarknetCfg& cfg, const std::filesystem::path& weights);

}  // namespace jishou
