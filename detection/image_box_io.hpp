// Image boxes as JSON: what `jishou detect` writes and what a building's given image boxes hold.
//   {"classes": ["xianren", "long", ...],
//    "boxes": [{"image": "IMG 0001.jpg", "box": [x0, y0, x1, y1], "class": "long",
//               "confidence": 0.83, "scores": [one per class]}]}      ("scores" optional)
#pragma once
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "detection/image_box.hpp"

namespace jishou {

// Parses the JSON above; DataError naming `source`, the box and the field for anything malformed
// (unknown key, class not in `classes`, x1 ≤ x0, non-finite or out-of-range numbers, wrong sizes).
ImageBoxes image_boxes_from_json(const nlohmann::json& j, const std::string& source);
ImageBoxes read_image_boxes(const std::filesystem::path& file);

// The JSON above (boxes in the order given); write_image_boxes writes it atomically.
nlohmann::ordered_json image_boxes_to_json(const ImageBoxes& boxes);
void write_image_boxes(const std::filesystem::path& file, const ImageBoxes& boxes);

}  // namespace jishou
