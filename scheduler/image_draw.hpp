// Drawing on the run's 8-bit RGB images (rows top down, width × height × 3 bytes): text (OpenCV's
// Hershey font: ASCII only), filled and outlined boxes, lines — for the preview's title, legend and
// scale bar and the report's component views.
#pragma once
#include <array>
#include <string>
#include <vector>

namespace jishou {

using Rgb = std::array<unsigned char, 3>;

struct RgbImage {
  int width = 0, height = 0;
  std::vector<unsigned char>& pixels;  // width × height × 3
};

// Text with its baseline's left end at (x, y); `scale` 1 ≈ 22 px capital height. Non-ASCII bytes
// are drawn as '?' (the font has no other glyphs).
void draw_text(RgbImage im, int x, int y, const std::string& text, const Rgb& colour, double scale = 0.5, int thickness = 1);
// Width and height (px) of the text as draw_text draws it.
std::array<int, 2> text_size(const std::string& text, double scale = 0.5, int thickness = 1);
void fill_box(RgbImage im, int x0, int y0, int x1, int y1, const Rgb& colour, double alpha = 1.0);
void outline_box(RgbImage im, int x0, int y0, int x1, int y1, const Rgb& colour, int thickness = 1);
// The image as PNG bytes (zlib level kPngCompression: a fast level, the images are small).
inline constexpr int kPngCompression = 1;
std::string png_bytes(const std::vector<unsigned char>& rgb, int width, int height);
void draw_line(RgbImage im, int x0, int y0, int x1, int y1, const Rgb& colour, int thickness = 1);

}  // namespace jishou
