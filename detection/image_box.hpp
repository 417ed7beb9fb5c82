// A detection in one photo: the type the detector (or a given label file) saw and where, in pixels.
// The detector produces these; the photos-to-cloud step turns them into 3D regions of the cloud.
#pragma once
#include <string>
#include <vector>

namespace jishou {

struct ImageBox {
  std::string image;        // photo file name as the camera poses name it (relative to the images folder)
  double x0 = 0, y0 = 0;    // top-left corner, pixels of the image as stored (x right, y down,
  double x1 = 0, y1 = 0;    //   0,0 = outer corner of the top-left pixel); x1 > x0, y1 > y0
  int cls = -1;             // best class: index into the class list the boxes come with
  double confidence = 0;    // score of the best class (objectness × p(class)), in [0, 1]
  std::vector<double> scores;  // score of every class (size = class count), or empty when only the best is known
};

// Boxes with the class labels their `cls` and `scores` index (detector class labels of the
// catalogue, library/catalogue.hpp detector_classes(), e.g. "long", "chuishou").
struct ImageBoxes {
  std::vector<std::string> classes;
  std::vector<ImageBox> boxes;
};

}  // namespace jishou
