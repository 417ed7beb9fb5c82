// Image boxes JSON: round trip and every malformed input named.
#include <gtest/gtest.h>

#include "detection/image_box_io.hpp"
#include "library/error.hpp"
#include "tests/test_support.hpp"

namespace jishou {
namespace {

ImageBoxes sample() {
  ImageBoxes b;
  b.classes = {"xianren", "long", "chuishou"};
  b.boxes.push_back({"IMG 0001 \"a\".jpg", 10.5, 20.25, 110.0, 90.0, 1, 0.83, {0.01, 0.83, 0.1}});
  b.boxes.push_back({"b.png", 0, 0, 1, 1, 2, 0.4, {}});
  return b;
}

TEST(ImageBoxIo, RoundTripKeepsEveryField) {
  test::TempDir tmp;
  write_image_boxes(tmp / "boxes.json", sample());
  const ImageBoxes r = read_image_boxes(tmp / "boxes.json");
  ASSERT_EQ(r.classes, sample().classes);
  ASSERT_EQ(r.boxes.size(), 2u);
  EXPECT_EQ(r.boxes[0].image, "IMG 0001 \"a\".jpg");
  EXPECT_DOUBLE_EQ(r.boxes[0].x0, 10.5);
  EXPECT_DOUBLE_EQ(r.boxes[0].y0, 20.25);
  EXPECT_DOUBLE_EQ(r.boxes[0].x1, 110.0);
  EXPECT_EQ(r.boxes[0].cls, 1);
  EXPECT_DOUBLE_EQ(r.boxes[0].confidence, 0.83);
  EXPECT_EQ(r.boxes[0].scores, (std::vector<double>{0.01, 0.83, 0.1}));
  EXPECT_TRUE(r.boxes[1].scores.empty());
  EXPECT_EQ(r.boxes[1].cls, 2);
}

void expect_error(const std::string& text, const std::string& needle) {
  SCOPED_TRACE(text);
  try {
    image_boxes_from_json(nlohmann::json::parse(text), "given.json");
    ADD_FAILURE() << "no error";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("given.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(ImageBoxIo, MalformedInputIsNamed) {
  const std::string c = R"("classes": ["long", "feng"], )";
  expect_error("[]", "expected an object");
  expect_error(R"({"boxes": []})", "'classes'");
  expect_error(R"({"classes": ["long", "long"], "boxes": []})", "listed twice");
  expect_error("{" + c + R"("boxes": [], "extra": 1})", "unknown key 'extra'");
  expect_error("{" + c + R"("boxes": [{"image": "a", "box": [0, 0, 1], "class": "long", "confidence": 0.5}]})", "box 0");
  expect_error("{" + c + R"("boxes": [{"image": "a", "box": [5, 0, 5, 1], "class": "long", "confidence": 0.5}]})",
               "empty box");
  expect_error("{" + c + R"("boxes": [{"image": "a", "box": [0, 0, 1, 1], "class": "lion", "confidence": 0.5}]})",
               "'lion' is not in 'classes'");
  expect_error("{" + c + R"("boxes": [{"image": "a", "box": [0, 0, 1, 1], "class": "long", "confidence": 1.5}]})",
               "[0, 1]");
  expect_error("{" + c + R"("boxes": [{"image": "a", "box": [0, 0, 1, 1], "class": "long"}]})", "'confidence' is missing");
  expect_error("{" + c + R"("boxes": [{"image": "a", "box": [0, 0, 1, 1], "class": "long", "confidence": 0.5, "scores": [0.5]}]})",
               "2 numbers");
  expect_error("{" + c + R"("boxes": [{"image": "", "box": [0, 0, 1, 1], "class": "long", "confidence": 0.5}]})", "'image'");
  expect_error("{" + c + R"("boxes": [{"image": "a", "box": [0, 0, 1, 1], "class": "long", "confidence": 0.5, "colour": 1}]})",
               "unknown key 'colour'");
}

TEST(ImageBoxIo, BadJsonNamesTheFile) {
  test::TempDir tmp;
  test::write_bytes(tmp / "bad.json", "{\"classes\": [");
  try {
    read_image_boxes(tmp / "bad.json");
    FAIL() << "no error";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json: not valid JSON"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_image_boxes(tmp / "absent.json"), MissingInput);
}

}  // namespace
}  // namespace jishou
