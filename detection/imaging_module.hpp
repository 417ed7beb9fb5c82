// The image and network module: libjishou_imaging.so holds the heavy dependencies (OpenCV
// imgcodecs and dnn, OpenImageIO: about 250 shared libraries) and is loaded on first use, so that
// the commands that read no image and run no network start without them (issue 14, item 14).
// Exceptions from the libraries (cv::Exception, std::exception) pass through unchanged: callers
// guard them as before. A handshake (API number, OpenCV version, build id) refuses a module of
// another build before any of its functions is called.
#pragma once
#include <memory>
#include <string>
#include <vector>

namespace cv {
class Mat;
}

namespace jishou {

inline constexpr int kImagingApi = 2;  // bumped with every change of ImagingNet's or ImagingModule's layout

// A network read by OpenCV dnn, on its CPU backend.
class ImagingNet {
 public:
  virtual ~ImagingNet() = default;
  // One forward pass over all unconnected outputs, on an 8-bit BGR image of the network's input
  // size (converted inside to an RGB float blob in [0, 1]).
  virtual std::vector<cv::Mat> forward(const cv::Mat& bgr8) = 0;
};

// What the module offers; one instance lives in the module for the process's life.
class ImagingModule {
 public:
  // The file as 8-bit BGR, read as COLMAP does (cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION:
  // EXIF rotation not applied); an empty Mat when OpenCV cannot decode it.
  virtual cv::Mat read_bgr(const std::string& path) const = 0;
  // cv::imencode(".png") of an 8-bit BGR image at zlib `compression` (0–9); false on failure.
  virtual bool encode_png(const cv::Mat& bgr8, int compression, std::vector<unsigned char>& out) const = 0;
  // A Darknet cfg + weights / an ONNX file read by OpenCV dnn (cv::Exception when it cannot).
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

// The handshake both sides compute from their own CV_VERSION and build id: "api=N opencv=X.Y.Z build=ID".
inline std::string imaging_handshake_of(const char* opencv_version, const char* build_id) {
  return "api=" + std::to_string(kImagingApi) + " opencv=" + opencv_version + " build=" + build_id;
}

// The module, loaded once (thread-safe) from $JISHOU_IMAGING_MODULE when set (the only place
// then), else next to the running executable, else the build tree. Error (exit 70) naming the
// places tried and why when none loads; a module that is there but fails to load or to shake
// hands stops the search (never another module silently).
const ImagingModule& imaging();

}  // namespace jishou
