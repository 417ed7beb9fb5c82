// libjishou_imaging.so: the ImagingModule over OpenCV imgcodecs + dnn and OpenImageIO. Thin on
// purpose: every check, error message and decision stays in the detection room.
#include "detection/imaging_module.hpp"

#include <OpenImageIO/imageio.h>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgcodecs.hpp>

namespace jishou {
namespace {

class DnnNet final : public ImagingNet {
 public:
  explicit DnnNet(cv::dnn::Net net) : net_(std::move(net)) {
    net_.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
    net_.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
    out_names_ = net_.getUnconnectedOutLayersNames();
  }
  std::vector<cv::Mat> forward(const cv::Mat& bgr8) override {
    net_.setInput(cv::dnn::blobFromImage(bgr8, 1.0 / 255.0, cv::Size(), cv::Scalar(), true, false, CV_32F));
    std::vector<cv::Mat> outs;
    net_.forward(outs, out_names_);
    return outs;
  }

 private:
  cv::dnn::Net net_;
  std::vector<std::string> out_names_;
};

class Module final : public ImagingModule {
 public:
  cv::Mat read_bgr(const std::string& path) const override {
    return cv::imread(path, cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION);
  }
  bool encode_png(const cv::Mat& bgr8, int compression, std::vector<unsigned char>& out) const override {
    return cv::imencode(".png", bgr8, out, {cv::IMWRITE_PNG_COMPRESSION, compression});
  }
  std::unique_ptr<ImagingNet> read_darknet(const std::string& cfg, const std::string& weights) const override {
    return std::make_unique<DnnNet>(cv::dnn::readNetFromDarknet(cfg, weights));
  }
  std::unique_ptr<ImagingNet> read_onnx(const std::string& onnx) const override {
    return std::make_unique<DnnNet>(cv::dnn::readNetFromONNX(onnx));
  }
  bool stored_size(const std::string& path, int& width, int& height, std::string& error) const override {
    auto in = OIIO::ImageInput::open(path);
    if (!in) {
      error = OIIO::geterror();
      return false;
    }
    width = in->spec().width;
    height = in->spec().height;
    in->close();
    return true;
  }
  bool write_rgb(const std::string& path, const unsigned char* rgb, int width, int height,
                 const std::string& compression, const std::string& software, std::string& error) const override {
    auto out = OIIO::ImageOutput::create(path);
    if (!out) {
      error = "OpenImageIO cannot write this format: " + OIIO::geterror();
      return false;
    }
    OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::UINT8);
    if (!compression.empty()) spec.attribute("Compression", compression);
    spec.attribute("Software", software);
    if (!out->open(path, spec) || !out->write_image(OIIO::TypeDesc::UINT8, rgb) || !out->close()) {
      error = out->geterror();
      return false;
    }
    return true;
  }
};

}  // namespace
}  // namespace jishou

// The handshake is plain C: it is called before anything whose layout could differ.
extern "C" __attribute__((visibility("default"))) const char* jishou_imaging_handshake() {
  static const std::string h = jishou::imaging_handshake_of(CV_VERSION, JISHOU_IMAGING_BUILD_ID);
  return h.c_str();
}

extern "C" __attribute__((visibility("default"))) const jishou::ImagingModule* jishou_imaging_module() {
  static const jishou::Module module;
  return &module;
}
