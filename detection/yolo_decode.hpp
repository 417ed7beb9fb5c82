// YOLO output decoding without OpenCV: letterbox geometry, the two output layouts (OpenCV's
// decoded Darknet rows and raw ONNX head tensors), mapping boxes back to the image, and a
// class-aware greedy NMS with a deterministic order.
#pragma once
#include <array>
#include <span>
#include <vector>

namespace jishou {

// The image scaled by one factor to fit the network input, centred, the rest padded grey.
// Coordinates are continuous pixels, 0,0 the outer corner of the top-left pixel.
struct Letterbox {
  int image_width = 0, image_height = 0;
  int input_width = 0, input_height = 0;
  int scaled_width = 0, scaled_height = 0;  // the image's size inside the input
  int pad_x = 0, pad_y = 0;                 // left and top padding
  double to_image_x(double x) const { return (x - pad_x) * image_width / double(scaled_width); }
  double to_image_y(double y) const { return (y - pad_y) * image_height / double(scaled_height); }
  double to_input_x(double x) const { return x * scaled_width / double(image_width) + pad_x; }
  double to_input_y(double y) const { return y * scaled_height / double(image_height) + pad_y; }
};
// scale = min(input_w / image_w, input_h / image_h); scaled sizes rounded (at least 1 pixel);
// padding split with the odd pixel on the right or bottom. All sizes > 0 (else UsageError).
Letterbox make_letterbox(int image_width, int image_height, int input_width, int input_height);

// A box in image pixels with its best class and every class's score (objectness × p(class)).
struct BoxCandidate {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int cls = -1;
  double score = 0;
  std::vector<double> scores;
};

// How the class columns of decoded rows are to be read.
enum class RowScores {
  times_objectness,   // already objectness × p(class): OpenCV's Darknet [yolo]/[region] output
  class_probability,  // p(class): multiplied by the objectness column here
};

// Decoded rows: `rows` × (5 + classes) floats, row-major: cx, cy, w, h as fractions of the
// network input, objectness, then one column per class. Appends every row whose best score is
// above `conf_threshold`, mapped through the letterbox and clamped to the image (boxes left
// empty by the clamp or with non-finite numbers are dropped).
void decode_rows(std::span<const float> data, int rows, int classes, RowScores kind, const Letterbox& lb,
                 double conf_threshold, std::vector<BoxCandidate>& out);

// A raw head tensor [1, A·(5+C), H, W] (NCHW; channel a·(5+C)+k is field k of anchor a):
// cx = (gx + σ(tx)) · stride_x, cy = (gy + σ(ty)) · stride_y with stride = input / grid,
// w = exp(tw) · anchor_w, h = exp(th) · anchor_h (anchors in input pixels),
// score of class c = σ(objectness) · σ(class c). Appends as decode_rows does.
void decode_raw_head(std::span<const float> data, int grid_height, int grid_width, int classes,
                     std::span<const std::array<float, 2>> anchors, const Letterbox& lb, double conf_threshold,
                     std::vector<BoxCandidate>& out);

// Intersection over union of two boxes (0 when either is empty).
double box_iou(const BoxCandidate& a, const BoxCandidate& b);

// Sorts by score (descending), then x0, y0, x1, y1, class (ascending); then, class by class,
// keeps a box unless it overlaps an already kept box of its class by IoU > iou_threshold
// (exactly at the threshold it is kept). Returns the kept boxes in the sorted order.
std::vector<BoxCandidate> class_nms(std::vector<BoxCandidate> boxes, double iou_threshold);

}  // namespace jishou
