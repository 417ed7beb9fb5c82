#include "scheduler/image_draw.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "detection/imaging_module.hpp"
#include "library/error.hpp"

namespace jishou {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

cv::Mat view(RgbImage im) { return cv::Mat(im.height, im.width, CV_8UC3, im.pixels.data()); }
cv::Scalar scalar(const Rgb& c) { return cv::Scalar(c[0], c[1], c[2]); }  // the buffer is RGB: no swap needed

std::string ascii(const std::string& text) {
  std::string out;
  for (unsigned char ch : text) {
    if ((ch & 0xC0) == 0x80) continue;  // a UTF-8 continuation byte: its lead byte already drew '?'
    out.push_back(ch < 0x80 ? char(ch) : '?');
  }
  return out;
}

}  // namespace

void draw_text(RgbImage im, int x, int y, const std::string& text, const Rgb& colour, double scale, int thickness) {
  cv::Mat m = view(im);
  cv::putText(m, ascii(text), cv::Point(x, y), kFont, scale, scalar(colour), thickness, cv::LINE_AA);
}

std::array<int, 2> text_size(const std::string& text, double scale, int thickness) {
  int baseline = 0;
  const cv::Size s = cv::getTextSize(ascii(text), kFont, scale, thickness, &baseline);
  return {s.width, s.height + baseline};
}

void fill_box(RgbImage im, int x0, int y0, int x1, int y1, const Rgb& colour, double alpha) {
  x0 = std::clamp(x0, 0, im.width), x1 = std::clamp(x1, 0, im.width);
  y0 = std::clamp(y0, 0, im.height), y1 = std::clamp(y1, 0, im.height);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      unsigned char* p = &im.pixels[3 * (std::size_t(y) * std::size_t(im.width) + std::size_t(x))];
      for (int k = 0; k < 3; ++k) p[k] = (unsigned char)std::lround((1 - alpha) * p[k] + alpha * colour[std::size_t(k)]);
    }
}

void outline_box(RgbImage im, int x0, int y0, int x1, int y1, const Rgb& colour, int thickness) {
  cv::Mat m = view(im);
  cv::rectangle(m, cv::Point(x0, y0), cv::Point(x1, y1), scalar(colour), thickness, cv::LINE_AA);
}

std::string png_bytes(const std::vector<unsigned char>& rgb, int width, int height) {
  cv::Mat bgr;
  cv::cvtColor(cv::Mat(height, width, CV_8UC3, const_cast<unsigned char*>(rgb.data())), bgr, cv::COLOR_RGB2BGR);
  std::vector<unsigned char> buf;
  if (!imaging().encode_png(bgr, kPngCompression, buf))
    throw Error(ExitCode::internal, "PNG encoding failed (OpenCV imencode)");
  return std::string(buf.begin(), buf.end());
}

void draw_line(RgbImage im, int x0, int y0, int x1, int y1, const Rgb& colour, int thickness) {
  cv::Mat m = view(im);
  cv::line(m, cv::Point(x0, y0), cv::Point(x1, y1), scalar(colour), thickness, cv::LINE_AA);
}

}  // namespace jishou
