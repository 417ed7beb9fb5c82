// The image and network module: libjishou_imaging.so holds the heavy dependencies (OpenCV
// imgcodecs and dnn, OpenImageIO: about 250 shared libraries) and is loaded on first use, so that
// the commands that read no image and run no network start without them (issue 14, item 14).
// Exceptions from the libraries (cv::Exception, std::exception) pass through unchanged: callers
// guard them as before. Both sides are built together; `kImagingApi` guards a stale module.
#pragma once
#include <memory>
#include <string>
#include <vector>

namespace cv {
class Mat;
}

namespace jishou {

inline constexpr int kImagingApi = 1;  // bumped with every change of ImagingModule's layout

// A network read by OpenCV dnn, on its CPU backend.
class ImagingNet {
 public:
  virtual ~ImagingNet() = default;
  virtual std::vector<std::string> out_names() = 0;
  // One forward pass on an 8-bit BGR image of the network's input size (scaled to [0, 1], RGB).
  virtual std::vector<cv::Mat> forward(const cv::Mat& bgr8) = 0;
};

// What the module offers; one instance lives in the module.
class ImagingModule {
 public:
  virtual int api() const = 0;
  // The file as 8-bit BGR, read as COLMAP does (cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION:
  // EXIF rotation not applied); an empty Mat when OpenCV cannot decode it.
  virtual cv::Mat read_bgr(const std::string& path) const = 0;
  // cv::imencode(".png") of an 8-bit BGR image at zlib `compression` (0–9); false on failure.
  virtual bool encode_png(const cv::Mat& bgr8, int compression, std::vector<unsigned char>& out) const = 0;
  virtual std::unique_ptr<ImagingNet> read_darknet(const std::string& cfg, const std::string& weights) const = 0;
  virtual std::unique_ptr<ImagingNet> read_onnx(const std::string& onnx) const = 0;
  // The stored pixel grid of an image file (OpenImageIO header, EXIF orientation not applied);
  // false with `error` set when OpenImageIO cannot open it.
  virtual bool stored_size(const std::string& path, int& width, int& height, std::string& error) const = 0;
  // Encodes 8-bit RGB pixels into `path` (format from its extension) with OpenImageIO's
  // "Compression" (may be empty) and "Software" attributes; false with `error` set on failure.
  virtual bool write_rgb(const std::string& path, const unsigned char* rgb, int width, int height,
                         const std::string& compression, const std::string& software, std::string& error) const = 0;

 protected:
  ~ImagingModule() = default;
};

// The module, loaded once (thread-safe) from $JISHOU_IMAGING_MODULE, else next to the running
// executable, else the build tree. Error (exit 70) naming every place tried and dlerror's reason
// when it cannot be loaded or is of another API.
const ImagingModule& imaging();

}  // namespace jishou
