// The ridge-beast detector: a YOLO network (Darknet cfg + weights, or ONNX) run on the CPU with
// OpenCV dnn. Checks the model files before OpenCV reads them (sizes, LFS pointers, SHA-256,
// classes), letterboxes each image, decodes the heads, applies class-aware NMS and returns the
// boxes in the image's pixels.
#pragma once
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "detection/image_box.hpp"
#include "detection/model_manifest.hpp"

namespace cv {
class Mat;
}

namespace jishou {

struct DetectorSettings {
  int input_size = 0;                    // square network input (pixels); 0: the manifest's or the cfg's
  std::optional<double> conf_threshold;  // unset: the manifest's (0.25 by default)
  std::optional<double> nms_threshold;   // unset: the manifest's (0.45 by default)
  int threads = 0;                       // OpenCV's threads (cv::setNumThreads); 0: granted_cpus()
};

class Detector {
 public:
  // Checks and loads the model a manifest describes. MissingInput for absent files; DataError
  // naming the file for bad cfgs, weights of the wrong size, LFS pointers, SHA-256 mismatches,
  // a class count other than the network's, or anything OpenCV throws while reading it;
  // UsageError for an input size the network cannot take or thresholds outside [0, 1].
  explicit Detector(const ModelManifest& model, const DetectorSettings& settings = {});
  static Detector from_manifest(const std::filesystem::path& manifest, const DetectorSettings& settings = {});
  // A Darknet cfg + weights; classes from a classes file, or the 14 detector classes when empty.
  static Detector from_darknet(const std::filesystem::path& cfg, const std::filesystem::path& weights,
                               const std::filesystem::path& classes_file = {}, const DetectorSettings& settings = {});
  ~Detector();
  Detector(Detector&&) noexcept;
  Detector& operator=(Detector&&) noexcept;

  const ModelManifest& model() const;
  const std::vector<std::string>& classes() const;
  int input_width() const;
  int input_height() const;
  double conf_threshold() const;
  double nms_threshold() const;
  int threads() const;

  // Boxes in one 8-bit image (BGR, or grey / BGRA, converted), named `image_name` in the result.
  ImageBoxes detect(const cv::Mat& image, const std::string& image_name);
  // Reads the file as COLMAP does (cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION: EXIF rotation
  // is not applied); `image_name` empty: the file name. MissingInput / DataError naming the file.
  ImageBoxes detect_file(const std::filesystem::path& image, const std::string& image_name = "");
  // Shapes of the network's outputs for one forward pass (Darknet heads: rows × (5 + classes)).
  std::vector<std::vector<int>> output_shapes();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reads a Darknet network with OpenCV 4.6 alone, none of the checks above, and discards it:
// every exception (cv::Exception, and std::out_of_range for a bad [route]) becomes a DataError
// naming the cfg. Detector reads through the same guard after its own checks.
void read_darknet_with_opencv(const std::filesystem::path& cfg, const std::filesystem::path& weights);

}  // namespace jishou
