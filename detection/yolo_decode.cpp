#include "detection/yolo_decode.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "library/error.hpp"

namespace jishou {

namespace {

double sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

// Appends one box given in network-input pixels (centre and size) with its class scores.
void add_box(double cx, double cy, double w, double h, std::vector<double>&& scores, const Letterbox& lb,
             double conf_threshold, std::vector<BoxCandidate>& out) {
  for (double& s : scores) s = std::clamp(std::isnan(s) ? 0.0 : s, 0.0, 1.0);
  int best = 0;
  for (std::size_t c = 1; c < scores.size(); ++c)
    if (scores[c] > scores[std::size_t(best)]) best = int(c);
  const double score = scores[std::size_t(best)];
  if (!(score > conf_threshold)) return;
  if (!std::isfinite(cx) || !std::isfinite(cy) || !std::isfinite(w) || !std::isfinite(h)) return;
  BoxCandidate b;
  b.x0 = std::clamp(lb.to_image_x(cx - w / 2), 0.0, double(lb.image_width));
  b.x1 = std::clamp(lb.to_image_x(cx + w / 2), 0.0, double(lb.image_width));
  b.y0 = std::clamp(lb.to_image_y(cy - h / 2), 0.0, double(lb.image_height));
  b.y1 = std::clamp(lb.to_image_y(cy + h / 2), 0.0, double(lb.image_height));
  if (!(b.x1 > b.x0) || !(b.y1 > b.y0)) return;
  b.cls = best;
  b.score = score;
  b.scores = std::move(scores);
  out.push_back(std::move(b));
}

}  // namespace

Letterbox make_letterbox(int image_width, int image_height, int input_width, int input_height) {
  if (image_width < 1 || image_height < 1 || input_width < 1 || input_height < 1)
    throw UsageError(fmt::format("letterbox of a {}×{} image into {}×{}: sizes must be positive", image_width,
                                 image_height, input_width, input_height));
  Letterbox lb;
  lb.image_width = image_width;
  lb.image_height = image_height;
  lb.input_width = input_width;
  lb.input_height = input_height;
  const double scale = std::min(double(input_width) / image_width, double(input_height) / image_height);
  lb.scaled_width = std::clamp(int(std::lround(image_width * scale)), 1, input_width);
  lb.scaled_height = std::clamp(int(std::lround(image_height * scale)), 1, input_height);
  lb.pad_x = (input_width - lb.scaled_width) / 2;
  lb.pad_y = (input_height - lb.scaled_height) / 2;
  return lb;
}

void decode_rows(std::span<const float> data, int rows, int classes, RowScores kind, const Letterbox& lb,
                 double conf_threshold, std::vector<BoxCandidate>& out) {
  const std::size_t cols = std::size_t(5 + classes);
  if (classes < 1 || rows < 0 || data.size() != std::size_t(rows) * cols)
    throw UsageError(fmt::format("decode_rows: {} floats for {} rows of {} columns", data.size(), rows, cols));
  for (int r = 0; r < rows; ++r) {
    const float* row = data.data() + std::size_t(r) * cols;
    std::vector<double> scores(static_cast<std::size_t>(classes));
    for (int c = 0; c < classes; ++c)
      scores[std::size_t(c)] = kind == RowScores::times_objectness ? double(row[5 + c]) : double(row[4]) * row[5 + c];
    add_box(double(row[0]) * lb.input_width, double(row[1]) * lb.input_height, double(row[2]) * lb.input_width,
            double(row[3]) * lb.input_height, std::move(scores), lb, conf_threshold, out);
  }
}

void decode_raw_head(std::span<const float> data, int grid_height, int grid_width, int classes,
                     std::span<const std::array<float, 2>> anchors, const Letterbox& lb, double conf_threshold,
                     std::vector<BoxCandidate>& out) {
  const std::size_t fields = std::size_t(5 + classes);
  const std::size_t plane = std::size_t(grid_height) * std::size_t(grid_width);
  if (classes < 1 || grid_height < 1 || grid_width < 1 || anchors.empty() ||
      data.size() != anchors.size() * fields * plane)
    throw UsageError(fmt::format("decode_raw_head: {} floats for {} anchors × {} fields × {}×{}", data.size(),
                                 anchors.size(), fields, grid_height, grid_width));
  const double stride_x = double(lb.input_width) / grid_width, stride_y = double(lb.input_height) / grid_height;
  for (std::size_t a = 0; a < anchors.size(); ++a) {
    const float* base = data.data() + a * fields * plane;
    auto at = [&](std::size_t k, std::size_t cell) { return double(base[k * plane + cell]); };
    for (int gy = 0; gy < grid_height; ++gy)
      for (int gx = 0; gx < grid_width; ++gx) {
        const std::size_t cell = std::size_t(gy) * std::size_t(grid_width) + std::size_t(gx);
        const double objectness = sigmoid(at(4, cell));
        std::vector<double> scores(static_cast<std::size_t>(classes));
        for (int c = 0; c < classes; ++c) scores[std::size_t(c)] = objectness * sigmoid(at(5 + std::size_t(c), cell));
        add_box((gx + sigmoid(at(0, cell))) * stride_x, (gy + sigmoid(at(1, cell))) * stride_y,
                std::exp(at(2, cell)) * anchors[a][0], std::exp(at(3, cell)) * anchors[a][1], std::move(scores), lb,
                conf_threshold, out);
      }
  }
}

double box_iou(const BoxCandidate& a, const BoxCandidate& b) {
  const double iw = std::min(a.x1, b.x1) - std::max(a.x0, b.x0);
  const double ih = std::min(a.y1, b.y1) - std::max(a.y0, b.y0);
  if (!(iw > 0) || !(ih > 0)) return 0.0;
  const double inter = iw * ih;
  const double uni = (a.x1 - a.x0) * (a.y1 - a.y0) + (b.x1 - b.x0) * (b.y1 - b.y0) - inter;
  return uni > 0 ? inter / uni : 0.0;
}

std::vector<BoxCandidate> class_nms(std::vector<BoxCandidate> boxes, double iou_threshold) {
  std::sort(boxes.begin(), boxes.end(), [](const BoxCandidate& a, const BoxCandidate& b) {
    if (a.score != b.score) return a.score > b.score;
    if (a.x0 != b.x0) return a.x0 < b.x0;
    if (a.y0 != b.y0) return a.y0 < b.y0;
    if (a.x1 != b.x1) return a.x1 < b.x1;
    if (a.y1 != b.y1) return a.y1 < b.y1;
    return a.cls < b.cls;
  });
  std::map<int, std::vector<std::size_t>> kept_by_class;
  std::vector<bool> keep(boxes.size(), false);
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    auto& kept = kept_by_class[boxes[i].cls];
    const bool suppressed =
        std::any_of(kept.begin(), kept.end(), [&](std::size_t k) { return box_iou(boxes[k], boxes[i]) > iou_threshold; });
    if (suppressed) continue;
    kept.push_back(i);
    keep[i] = true;
  }
  std::vector<BoxCandidate> out;
  for (std::size_t i = 0; i < boxes.size(); ++i)
    if (keep[i]) out.push_back(std::move(boxes[i]));
  return out;
}

}  // namespace jishou
