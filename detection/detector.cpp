#include "detection/detector.hpp"

#include <fmt/format.h>

#include <stdexcept>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "detection/darknet_cfg.hpp"
#include "detection/imaging_module.hpp"
#include "detection/yolo_decode.hpp"
#include "library/catalogue.hpp"
#include "library/cpus.hpp"
#include "library/error.hpp"

namespace jishou {
namespace fs = std::filesystem;

namespace {

// Runs `f`, turning every exception OpenCV (or the standard library inside it) throws into a
// DataError naming `file`; jishou's own errors pass through.
template <typename F>
auto opencv_guard(const fs::path& file, const char* doing, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const Error&) {
    throw;
  } catch (const cv::Exception& e) {
    throw DataError(file, fmt::format("OpenCV could not {}: {}", doing, e.err.empty() ? e.what() : e.err));
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::out_of_range& e) {
    throw DataError(file, fmt::format("OpenCV could not {} (std::out_of_range: {})", doing, e.what()));
  } catch (const std::exception& e) {
    throw DataError(file, fmt::format("OpenCV could not {} (std::exception: {})", doing, e.what()));
  }
}

std::unique_ptr<ImagingNet> read_darknet(const fs::path& cfg, const fs::path& weights) {
  const ImagingModule& im = imaging();
  return opencv_guard(cfg, "read the Darknet network", [&] { return im.read_darknet(cfg.string(), weights.string()); });
}

}  // namespace

void read_darknet_with_opencv(const fs::path& cfg, const fs::path& weights) { (void)read_darknet(cfg, weights); }

struct Detector::Impl {
  ModelManifest model;
  std::unique_ptr<ImagingNet> net;
  std::vector<YoloHead> heads;  // Darknet: the cfg's heads at the input size (rows to expect)
  int width = 0, height = 0;
  double conf = 0.25, nms = 0.45;
  int threads = 1;

  // One pass on an 8-bit BGR canvas of the input size.
  std::vector<cv::Mat> forward(const cv::Mat& canvas) {
    const fs::path& file = model.is_onnx() ? model.onnx : model.cfg;
    return opencv_guard(file, "run the network", [&] { return net->forward(canvas); });
  }

  void decode(const std::vector<cv::Mat>& outs, const Letterbox& lb, std::vector<BoxCandidate>& found) const {
    const int classes = int(model.classes.size());
    if (!model.is_onnx()) {
      if (outs.size() != heads.size())
        throw DataError(model.cfg, fmt::format("OpenCV gives {} outputs, the cfg has {} heads", outs.size(), heads.size()));
      for (std::size_t i = 0; i < outs.size(); ++i) {
        const cv::Mat& o = outs[i];
        if (o.dims != 2 || o.type() != CV_32F || o.cols != 5 + classes || o.rows != heads[i].rows() ||
            !o.isContinuous())
          throw DataError(model.cfg, fmt::format("OpenCV's output {} is {}×{}, the cfg walk expects {}×{}", i, o.rows,
                                                 o.cols, heads[i].rows(), 5 + classes));
        decode_rows({o.ptr<float>(), o.total()}, o.rows, classes, RowScores::times_objectness, lb, conf, found);
      }
      return;
    }
    for (std::size_t i = 0; i < outs.size(); ++i) {
      const cv::Mat& o = outs[i];
      const std::string shape = o.dims == 4 ? fmt::format("{}×{}×{}×{}", o.size[0], o.size[1], o.size[2], o.size[3])
                                            : fmt::format("{} dims", o.dims);
      if (o.dims != 4 || o.size[0] != 1 || o.type() != CV_32F || !o.isContinuous())
        throw DataError(model.onnx, fmt::format("output {} has shape {}; expected a raw head [1, A·(5+C), H, W]", i, shape));
      const int gh = o.size[2], gw = o.size[3];
      const OnnxHead* head = nullptr;
      for (const auto& h : model.heads)
        if (gw * h.stride == width && gh * h.stride == height) head = &h;
      if (!head)
        throw DataError(model.onnx, fmt::format("output {} ({}) has a grid of stride {}×{}, which no head in {} has", i,
                                                shape, double(width) / gw, double(height) / gh, model.file.string()));
      if (o.size[1] != int(head->anchors.size()) * (5 + classes))
        throw DataError(model.onnx, fmt::format("output {} has {} channels; {} anchors × (5 + {} classes) = {}", i,
                                                o.size[1], head->anchors.size(), classes,
                                                head->anchors.size() * std::size_t(5 + classes)));
      decode_raw_head({o.ptr<float>(), o.total()}, gh, gw, classes, head->anchors, lb, conf, found);
    }
  }
};

Detector::Detector(const ModelManifest& model, const DetectorSettings& settings) : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.model = model;
  d.conf = settings.conf_threshold.value_or(model.conf_threshold);
  d.nms = settings.nms_threshold.value_or(model.nms_threshold);
  if (!(d.conf >= 0 && d.conf <= 1)) throw UsageError(fmt::format("confidence threshold {} is not in [0, 1]", d.conf));
  if (!(d.nms >= 0 && d.nms <= 1)) throw UsageError(fmt::format("NMS IoU threshold {} is not in [0, 1]", d.nms));
  if (settings.input_size < 0) throw UsageError(fmt::format("input size {} is negative", settings.input_size));
  if (settings.threads < 0) throw UsageError(fmt::format("thread count {} is negative", settings.threads));
  d.threads = settings.threads > 0 ? settings.threads : granted_cpus();
  if (model.classes.empty()) throw UsageError("the model names no classes");
  verify_model_files(model);

  if (model.is_onnx()) {
    check_not_pointer_file(model.onnx);
    d.width = settings.input_size > 0 ? settings.input_size : model.input_width;
    d.height = settings.input_size > 0 ? settings.input_size : model.input_height;
    const ImagingModule& im = imaging();
    d.net = opencv_guard(model.onnx, "read the ONNX model", [&] { return im.read_onnx(model.onnx.string()); });
  } else {
    DarknetCfg cfg = read_darknet_cfg(model.cfg);
    if (cfg.classes != int(model.classes.size()))
      throw DataError(model.cfg, fmt::format("the network has {} classes, {} names {}", cfg.classes,
                                             model.file.string(), model.classes.size()));
    if (cfg.channels != 3)
      throw DataError(model.cfg, fmt::format("[net] channels={}: the detector feeds colour images (3)", cfg.channels));
    d.width = settings.input_size > 0 ? settings.input_size : model.input_width > 0 ? model.input_width : cfg.width;
    d.height = settings.input_size > 0 ? settings.input_size : model.input_height > 0 ? model.input_height : cfg.height;
    if (d.width != cfg.width || d.height != cfg.height) {
      try {
        cfg = darknet_cfg_at_size(cfg, d.width, d.height);
      } catch (const DataError& e) {
        throw UsageError(fmt::format("input size {}×{} does not fit the network: {}", d.width, d.height, e.what()));
      }
    }
    check_darknet_weights(cfg, model.weights);
    d.heads = cfg.heads;
    d.net = read_darknet(model.cfg, model.weights);
  }
}

Detector Detector::from_manifest(const fs::path& manifest, const DetectorSettings& settings) {
  return Detector(read_model_manifest(manifest), settings);
}

Detector Detector::from_darknet(const fs::path& cfg, const fs::path& weights, const fs::path& classes_file,
                                const DetectorSettings& settings) {
  ModelManifest m;
  m.file = cfg;
  m.name = cfg.stem().string();
  m.cfg = cfg;
  m.weights = weights;
  if (!classes_file.empty()) {
    m.classes = read_class_file(classes_file);
  } else {
    for (const auto& c : detector_classes()) m.classes.push_back(c.label);
  }
  return Detector(m, settings);
}

Detector::~Detector() = default;
Detector::Detector(Detector&&) noexcept = default;
Detector& Detector::operator=(Detector&&) noexcept = default;

const ModelManifest& Detector::model() const { return impl_->model; }
const std::vector<std::string>& Detector::classes() const { return impl_->model.classes; }
int Detector::input_width() const { return impl_->width; }
int Detector::input_height() const { return impl_->height; }
double Detector::conf_threshold() const { return impl_->conf; }
double Detector::nms_threshold() const { return impl_->nms; }
int Detector::threads() const { return impl_->threads; }

ImageBoxes Detector::detect(const cv::Mat& image, const std::string& image_name) {
  Impl& d = *impl_;
  if (image.empty() || image.depth() != CV_8U)
    throw DataError(image_name, "not an 8-bit image (empty, or another pixel depth)");
  cv::Mat bgr;
  if (image.channels() == 1) {
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR);
  } else if (image.channels() == 3) {
    bgr = image;
  } else {
    throw DataError(image_name, fmt::format("an image with {} channels", image.channels()));
  }
  const Letterbox lb = make_letterbox(bgr.cols, bgr.rows, d.width, d.height);
  cv::setNumThreads(d.threads);
  cv::Mat canvas(d.height, d.width, CV_8UC3, cv::Scalar(128, 128, 128));
  cv::resize(bgr, canvas(cv::Rect(lb.pad_x, lb.pad_y, lb.scaled_width, lb.scaled_height)),
             cv::Size(lb.scaled_width, lb.scaled_height), 0, 0, cv::INTER_LINEAR);
  const std::vector<cv::Mat> outs = d.forward(canvas);
  std::vector<BoxCandidate> found;
  d.decode(outs, lb, found);
  ImageBoxes result;
  result.classes = d.model.classes;
  for (BoxCandidate& c : class_nms(std::move(found), d.nms))
    result.boxes.push_back({image_name, c.x0, c.y0, c.x1, c.y1, c.cls, c.score, std::move(c.scores)});
  return result;
}

ImageBoxes Detector::detect_file(const fs::path& image, const std::string& image_name) {
  std::error_code ec;
  if (!fs::is_regular_file(image, ec)) throw MissingInput(image, "no such image file");
  const ImagingModule& im = imaging();
  const cv::Mat m = opencv_guard(image, "read the image", [&] { return im.read_bgr(image.string()); });
  if (m.empty()) throw DataError(image, "cannot be read as an image (not a format OpenCV reads, or damaged)");
  return detect(m, image_name.empty() ? image.filename().string() : image_name);
}

std::vector<std::vector<int>> Detector::output_shapes() {
  Impl& d = *impl_;
  cv::setNumThreads(d.threads);
  const cv::Mat grey(d.height, d.width, CV_8UC3, cv::Scalar(128, 128, 128));
  std::vector<std::vector<int>> shapes;
  for (const cv::Mat& o : d.forward(grey)) {
    std::vector<int> s;
    for (int i = 0; i < o.dims; ++i) s.push_back(o.size[i]);
    shapes.push_back(std::move(s));
  }
  return shapes;
}

}  // namespace jishou
