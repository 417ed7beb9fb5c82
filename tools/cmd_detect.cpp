// `jishou detect IMAGES... (--model MANIFEST | --cfg CFG --weights WEIGHTS [--classes FILE])`:
// runs the ridge-beast detector on photos and prints the boxes (a table, or image-boxes JSON).
#include <fmt/format.h>

#include <iostream>
#include <nlohmann/json.hpp>

#include "detection/detector.hpp"
#include "detection/image_box_io.hpp"
#include "library/atomic_file.hpp"
#include "library/catalogue.hpp"
#include "library/error.hpp"
#include "library/log.hpp"
#include "tools/command_registry.hpp"

namespace {
namespace fs = std::filesystem;

struct Options {
  std::vector<std::string> images;
  std::string model, cfg, weights, classes, out, images_dir;
  int size = 0;
  int threads = 0;
  double conf = -1, nms = -1;  // < 0: the model's
  bool json = false;
};

const char* hanzi_of(const std::string& label) {
  for (const auto& c : jishou::detector_classes())
    if (label == c.label) return c.hanzi;
  return "";
}

// The name boxes carry: the path relative to --images-dir (as camera poses name photos), else the file name.
std::string image_name(const Options& o, const fs::path& image) {
  if (o.images_dir.empty()) return image.filename().string();
  const fs::path rel = fs::absolute(image).lexically_normal().lexically_relative(fs::absolute(o.images_dir).lexically_normal());
  if (rel.empty() || *rel.begin() == "..")
    throw jishou::UsageError(fmt::format("{} is not inside --images-dir {}", image.string(), o.images_dir));
  return rel.generic_string();
}

void run(const Options& o) {
  if (o.model.empty() && o.cfg.empty())
    throw jishou::UsageError("detect: give --model MANIFEST, or --cfg CFG --weights WEIGHTS");
  jishou::DetectorSettings settings;
  settings.input_size = o.size;
  if (o.conf >= 0) settings.conf_threshold = o.conf;
  if (o.nms >= 0) settings.nms_threshold = o.nms;
  settings.threads = o.threads;
  jishou::Detector detector = o.model.empty()
                                  ? jishou::Detector::from_darknet(o.cfg, o.weights, o.classes, settings)
                                  : jishou::Detector::from_manifest(o.model, settings);
  const auto& m = detector.model();
  const std::string model_files =
      m.is_onnx() ? m.onnx.string() : fmt::format("{} + {}", m.cfg.string(), m.weights.string());
  jishou::log_info("detect: {} ({}), input {}×{}, {} classes, conf > {}, NMS IoU {}, {} threads", model_files,
           m.is_onnx() ? "ONNX" : "Darknet", detector.input_width(), detector.input_height(), detector.classes().size(),
           detector.conf_threshold(), detector.nms_threshold(), detector.threads());

  jishou::ImageBoxes all;
  all.classes = detector.classes();
  std::vector<std::pair<std::string, std::size_t>> per_image;
  for (const std::string& image : o.images) {
    jishou::ImageBoxes b = detector.detect_file(image, image_name(o, image));
    per_image.emplace_back(image_name(o, image), b.boxes.size());
    for (auto& box : b.boxes) all.boxes.push_back(std::move(box));
  }

  nlohmann::ordered_json j = jishou::image_boxes_to_json(all);
  j["detector"] = {{"model", m.file.string()},
                   {"format", m.is_onnx() ? "onnx" : "darknet"},
                   {"input_size", {detector.input_width(), detector.input_height()}},
                   {"conf_threshold", detector.conf_threshold()},
                   {"nms_threshold", detector.nms_threshold()}};
  if (!o.out.empty()) jishou::write_text_atomic(o.out, j.dump(1) + "\n");
  if (o.json) {
    std::cout << j.dump(1) << "\n";
    return;
  }
  std::cout << fmt::format("model   {} ({}), input {}×{}, {} classes, conf > {}, NMS IoU {}\n", model_files,
                           m.is_onnx() ? "ONNX" : "Darknet", detector.input_width(), detector.input_height(),
                           detector.classes().size(), detector.conf_threshold(), detector.nms_threshold());
  std::cout << fmt::format("{:<28} {:<9} {:<4} {:>6} {:>9} {:>9} {:>9} {:>9}\n", "image", "class", "", "conf", "x0",
                           "y0", "x1", "y1");
  for (const auto& b : all.boxes) {
    const std::string& label = all.classes[std::size_t(b.cls)];
    std::cout << fmt::format("{:<28} {:<9} {:<4} {:>6.3f} {:>9.1f} {:>9.1f} {:>9.1f} {:>9.1f}\n", b.image, label,
                             hanzi_of(label), b.confidence, b.x0, b.y0, b.x1, b.y1);
  }
  for (const auto& [name, n] : per_image) std::cout << fmt::format("{}: {} box{}\n", name, n, n == 1 ? "" : "es");
  if (!o.out.empty()) std::cout << fmt::format("wrote {}\n", o.out);
}

void setup(CLI::App& app, int&) {
  auto opts = std::make_shared<Options>();
  auto* sub = app.add_subcommand(
      "detect", "Detect ridge beasts in photos with a YOLO model (Darknet cfg + weights or ONNX, OpenCV dnn, CPU)");
  sub->add_option("IMAGES", opts->images, "Photos (JPEG, PNG, TIFF...; EXIF orientation is ignored, as COLMAP does)")
      ->required();
  auto* model = sub->add_option("--model", opts->model, "Model manifest (JSON: cfg + weights or onnx, classes, sha256)");
  auto* cfg = sub->add_option("--cfg", opts->cfg, "Darknet network config (.cfg)");
  auto* weights = sub->add_option("--weights", opts->weights, "Darknet weights (.weights), checked against the cfg");
  auto* classes = sub->add_option(
      "--classes", opts->classes, "With --cfg: classes file (Darknet .names or classes.txt); default: the 14 classes");
  model->excludes(cfg)->excludes(weights)->excludes(classes);
  cfg->needs(weights);
  weights->needs(cfg);
  classes->needs(cfg);
  sub->add_option("--size", opts->size, "Square network input in pixels (default: the model's)")
      ->check(CLI::Range(32, 4096));
  sub->add_option("--conf", opts->conf,
                  "Keep boxes whose best score (objectness × p(class)) is above this (default: the model's, 0.25). "
                  "OpenCV's Darknet [yolo] layer already zeroes scores at or below its cfg 'thresh' (0.2)")
      ->check(CLI::Range(0.0, 1.0));
  sub->add_option("--nms", opts->nms, "Suppress same-class boxes overlapping more than this IoU (default 0.45)")
      ->check(CLI::Range(0.0, 1.0));
  sub->add_option("--threads", opts->threads, "OpenCV threads (default: the CPUs granted to the process)")
      ->check(CLI::Range(1, 4096));
  sub->add_option("--images-dir", opts->images_dir,
                  "Name boxes by the image path relative to this folder (as camera poses do); default: file name");
  sub->add_option("--out", opts->out, "Also write the image-boxes JSON to this file (atomically)");
  sub->add_flag("--json", opts->json, "Print the image-boxes JSON instead of the table");
  sub->footer(jishou::cli::example("jishou detect photos/IMG_0001.jpg photos/IMG_0002.jpg --model ridge-yolov3.json "
                                   "--images-dir photos --out boxes.json") +
              "  jishou detect demo.jpg --cfg yolov3-tiny-ridge.cfg --weights yolov3-tiny-ridge.weights --json\n");
  sub->callback([opts] { run(*opts); });
}

}  // namespace
JISHOU_REGISTER_COMMAND(320, setup);
