// The YOLO detector: cfg parser and weight counts, weights-file checks, OpenCV loading and head
// shapes, decoding of crafted tensors, letterbox geometry, class-aware NMS, manifests, the CLI.
// No trained weights exist here: fixtures write weights of the exact size. Random weights give
// meaningless detections; the "fixed head" fixture zeroes the last convolution's weights so its
// biases alone decide what the head outputs, which makes the boxes known in advance.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <set>
#include <tuple>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "detection/darknet_cfg.hpp"
#include "synth/darknet_fixture.hpp"
#include "detection/detector.hpp"
#include "detection/image_box_io.hpp"
#include "detection/model_manifest.hpp"
#include "detection/yolo_decode.hpp"
#include "library/atomic_file.hpp"
#include "library/catalogue.hpp"
#include "library/error.hpp"
#include "library/sha256.hpp"
#include "tests/fixtures.hpp"
#include "tests/test_support.hpp"

namespace jishou {
namespace {
namespace fs = std::filesystem;

// A tiny YOLO network for fast tests: 64×64 input, one conv (stride 2), a maxpool, a 1×1 conv
// to 3 × (14 + 5) = 57 channels and one [yolo] head on a 16×16 grid (the 14 detector classes).
const char* kTinyCfg = R"([net]
width=64
height=64
channels=3

[convolutional]
batch_normalize=1
filters=8
size=3
stride=2
pad=1
activation=leaky

[maxpool]
size=2
stride=2

[convolutional]
size=1
stride=1
pad=1
filters=57
activation=linear

[yolo]
mask=0,1,2
anchors=10,14,23,27,37,58
classes=14
num=3
)";
// Floats of kTinyCfg: conv 1: 8 biases + 3 × 8 batch-norm + 8·3·3·3 weights = 248;
// conv 2: 57 biases + 57·8 weights = 513.
constexpr std::uint64_t kTinyFloats = 248 + 513;

double logit(double p) { return std::log(p / (1 - p)); }
double sigmoid(double x) { return 1 / (1 + std::exp(-x)); }

// Biases of the tiny network's last conv (layer 2) for a known head output at every cell:
// anchor 0 with objectness σ(3) and class `cls` σ(2), box centre at (gx + 0.5, gy + 0.5) cells,
// size 0.25 × anchor (10×14 px → 2.5 × 3.5 px); anchors 1 and 2 with objectness σ(-8).
std::vector<float> fixed_head_biases(int cls) {
  std::vector<float> b(57, -8.0f);
  b[0] = 0.0f;                             // tx: σ = 0.5
  b[1] = 0.0f;                             // ty
  b[2] = float(std::log(0.25));            // tw
  b[3] = float(std::log(0.25));            // th
  b[4] = 3.0f;                             // objectness
  b[std::size_t(5 + cls)] = 2.0f;          // the class
  return b;
}
constexpr int kFixedClass = 5;  // tianma
const double kFixedScore = sigmoid(3) * sigmoid(2);

struct TinyModel {
  test::TempDir dir;
  fs::path cfg, weights, fixed_weights;
  TinyModel() {
    cfg = dir / "tiny.cfg";
    weights = dir / "tiny.weights";
    fixed_weights = dir / "tiny-fixed.weights";
    write_text_atomic(cfg, kTinyCfg);
    const DarknetCfg c = read_darknet_cfg(cfg);
    write_darknet_fixture_weights(c, weights);
    WeightsFixture f;
    f.fixed_biases[2] = fixed_head_biases(kFixedClass);
    write_darknet_fixture_weights(c, fixed_weights, f);
  }
};
const TinyModel& tiny() {
  static TinyModel m;
  return m;
}

// Expects a DataError whose message holds every needle.
template <typename F>
void expect_data_error(F&& f, std::initializer_list<std::string> needles) {
  try {
    f();
    ADD_FAILURE() << "no error";
  } catch (const DataError& e) {
    for (const auto& n : needles) EXPECT_NE(std::string(e.what()).find(n), std::string::npos) << e.what() << "\nwanted: " << n;
  }
}

// ---------------------------------------------------------------------------------------------
// cfg parser

// Floats of one conv layer: biases, batch-norm scale/mean/variance, weights.
std::uint64_t conv(std::uint64_t in, std::uint64_t out, std::uint64_t k, bool bn = true) {
  return out * (bn ? 4 : 1) + out * in * k * k;
}

// YOLOv3 (Darknet-53 backbone + 3 heads) counted from its published architecture, not the cfg.
std::uint64_t yolov3_floats(std::uint64_t classes) {
  const std::uint64_t head = 3 * (classes + 5);
  auto res = [](std::uint64_t c, int n) { return n * (conv(c, c / 2, 1) + conv(c / 2, c, 3)); };
  std::uint64_t n = conv(3, 32, 3) + conv(32, 64, 3) + res(64, 1) + conv(64, 128, 3) + res(128, 2) +
                    conv(128, 256, 3) + res(256, 8) + conv(256, 512, 3) + res(512, 8) + conv(512, 1024, 3) +
                    res(1024, 4);
  // Head 1 (13×13 at 416): 3 × (1×1 to 512, 3×3 to 1024), then the output conv.
  n += 3 * (conv(1024, 512, 1) + conv(512, 1024, 3)) + conv(1024, head, 1, false);
  // Route to the last 512, 1×1 to 256, upsample, concat with the 512 of layer 61 → 768.
  n += conv(512, 256, 1) + conv(768, 256, 1) + conv(256, 512, 3) + 2 * (conv(512, 256, 1) + conv(256, 512, 3)) +
       conv(512, head, 1, false);
  // Route to the last 256, 1×1 to 128, upsample, concat with the 256 of layer 36 → 384.
  n += conv(256, 128, 1) + conv(384, 128, 1) + conv(128, 256, 3) + 2 * (conv(256, 128, 1) + conv(128, 256, 3)) +
       conv(256, head, 1, false);
  return n;
}

TEST(DarknetCfg, TinyFixtureWalk) {
  const DarknetCfg c = parse_darknet_cfg(kTinyCfg, "tiny.cfg");
  EXPECT_EQ(c.weight_count, kTinyFloats);
  ASSERT_EQ(c.layers.size(), 4u);
  EXPECT_EQ(c.layers[0].channels, 8);
  EXPECT_EQ(c.layers[0].height, 32);
  EXPECT_EQ(c.layers[1].height, 16);
  EXPECT_EQ(c.layers[2].in_channels, 8);
  ASSERT_EQ(c.heads.size(), 1u);
  EXPECT_EQ(c.heads[0].grid_width, 16);
  EXPECT_EQ(c.heads[0].rows(), 16 * 16 * 3);
  EXPECT_EQ(c.classes, 14);
  EXPECT_FLOAT_EQ(c.heads[0].anchors[2][1], 58.0f);
}

TEST(DarknetCfg, SharedCfgsGiveTheirWeightCounts) {
  JISHOU_REQUIRE_SHARED(shared);
  const fs::path dir = shared / "data/darknet-yolo-cfg";
  // yolov3-tiny: the figure of shared/notes/darknet-weights.md.
  const DarknetCfg tiny_cfg = read_darknet_cfg(dir / "yolov3-tiny.cfg");
  EXPECT_EQ(tiny_cfg.weight_count, 8'858'734u);
  ASSERT_EQ(tiny_cfg.heads.size(), 2u);
  EXPECT_EQ(tiny_cfg.heads[0].rows(), 507);   // 13 × 13 × 3
  EXPECT_EQ(tiny_cfg.heads[1].rows(), 2028);  // 26 × 26 × 3
  EXPECT_EQ(tiny_cfg.layers[20].channels, 128 + 256);  // route -1, 8: upsampled 128 + layer 8's 256
  // yolov3: counted independently; 62,001,757 is also (248,007,048 − 20) / 4, the size of the
  // published yolov3.weights.
  const DarknetCfg v3 = read_darknet_cfg(dir / "yolov3.cfg");
  EXPECT_EQ(yolov3_floats(80), 62'001'757u);
  EXPECT_EQ(v3.weight_count, yolov3_floats(80));
  ASSERT_EQ(v3.heads.size(), 3u);
  EXPECT_EQ(v3.width, 608);
  EXPECT_EQ(v3.heads[0].grid_width, 19);
  EXPECT_EQ(v3.heads[2].grid_width, 76);
  // yolov3-spp: yolov3 plus a 1×1 conv 1024 → 512 before the pyramid, whose 4 × 512 = 2048 channels
  // then feed the 1×1 conv to 512 that read 1024 in yolov3.
  const DarknetCfg spp = read_darknet_cfg(dir / "yolov3-spp.cfg");
  EXPECT_EQ(spp.weight_count, yolov3_floats(80) + conv(1024, 512, 1) + (conv(2048, 512, 1) - conv(1024, 512, 1)));
  // yolov2-tiny: 6 conv+maxpool stages (16..512), 1024, 512, then 5 × (80 + 5) = 425 outputs.
  const DarknetCfg v2 = read_darknet_cfg(dir / "yolov2-tiny.cfg");
  EXPECT_EQ(v2.weight_count, conv(3, 16, 3) + conv(16, 32, 3) + conv(32, 64, 3) + conv(64, 128, 3) +
                                 conv(128, 256, 3) + conv(256, 512, 3) + conv(512, 1024, 3) + conv(1024, 512, 3) +
                                 conv(512, 425, 1, false));
  EXPECT_EQ(v2.weight_count, 11'237'145u);  // (44,948,600 − 20) / 4: the published yolov2-tiny.weights
  ASSERT_EQ(v2.heads.size(), 1u);
  EXPECT_TRUE(v2.heads[0].region);
  EXPECT_EQ(v2.heads[0].rows(), 13 * 13 * 5);
}

TEST(DarknetCfg, RetargetToTheDetectorClasses) {
  JISHOU_REQUIRE_SHARED(shared);
  const std::string text = read_file(shared / "data/darknet-yolo-cfg/yolov3-tiny.cfg");
  const DarknetCfg ridge = parse_darknet_cfg(retarget_darknet_cfg(text, "yolov3-tiny.cfg", 14), "ridge.cfg");
  EXPECT_EQ(ridge.classes, 14);
  // Only the two output convs change: 255 → 57 filters, from 512 and 256 input channels.
  EXPECT_EQ(ridge.weight_count, 8'858'734u - (255 - 57) * (1 + 512) - (255 - 57) * (1 + 256));
  EXPECT_EQ(ridge.layers.size(), read_darknet_cfg(shared / "data/darknet-yolo-cfg/yolov3-tiny.cfg").layers.size());
}

TEST(DarknetCfg, MalformedCfgsNameFileAndLine) {
  const std::string base = "[net]\nwidth=64\nheight=64\n";  // lines 1-3
  const std::string conv57 = "[convolutional]\nfilters=57\nsize=1\n";
  const std::string yolo = "[yolo]\nmask=0,1,2\nanchors=10,14,23,27,37,58\nclasses=14\nnum=3\n";
  auto parse = [](const std::string& t) { return [t] { parse_darknet_cfg(t, "bad.cfg"); }; };
  expect_data_error(parse(base + "[convolutionl]\nfilters=8\n"), {"bad.cfg:4:", "unknown section [convolutionl]"});
  expect_data_error(parse(base + "[convolutional]\nfilters=abc\nsize=3\n"),
                    {"bad.cfg:5:", "'filters' must be an integer (got 'abc')"});
  expect_data_error(parse(base + conv57 + "[route]\nlayers=-9\n" + yolo),
                    {"bad.cfg:8:", "names layer -9", "no such layer"});
  expect_data_error(parse("# a comment\n[convolutional]\nfilters=8\nsize=3\n"), {"bad.cfg:2:", "missing [net]"});
  expect_data_error(parse("width=64\n[net]\n"), {"bad.cfg:1:", "missing [net]"});
  expect_data_error(parse(""), {"bad.cfg:1:", "missing [net]"});
  expect_data_error(parse(base + "[convolutional]\nfilters=45\nsize=1\n" + yolo),
                    {"bad.cfg:7:", "3×(14+5) = 57 channels", "gives 45"});
  expect_data_error(parse(base + "[convolutional]\nfilters=57\nsize=1\nactivation=relu\n" + yolo),
                    {"bad.cfg:7:", "activation 'relu'"});
  expect_data_error(parse(base + "[convolutional]\nfilters=57\nfilters=8\nsize=1\n" + yolo),
                    {"bad.cfg:6:", "'filters' is repeated", "first on line 5"});
  expect_data_error(parse(base + conv57 + "[yolo]\nmask=0,1,5\nanchors=10,14,23,27,37,58\nclasses=14\nnum=3\n"),
                    {"bad.cfg:8:", "mask index 5"});
  expect_data_error(parse(base + conv57 + "[shortcut]\nfrom=3\n" + yolo), {"bad.cfg:8:", "names layer 3"});
  expect_data_error(parse(base + "[convolutional]\nfilters=57\nsize=1\nstride=0\n" + yolo),
                    {"bad.cfg:7:", "'stride' must be in [1, 1000] (got 0)"});
  expect_data_error(parse(base + "filters\n"), {"bad.cfg:4:", "expected key=value"});
  expect_data_error(parse(base + conv57), {"bad.cfg:1:", "no [yolo] or [region] head"});
  // A size the network cannot take: at 400 px yolov3-tiny's route joins 26×26 (upsampled 13) and 25×25.
  JISHOU_REQUIRE_SHARED(shared);
  const DarknetCfg t = read_darknet_cfg(shared / "data/darknet-yolo-cfg/yolov3-tiny.cfg");
  expect_data_error([&] { darknet_cfg_at_size(t, 400, 400); }, {"yolov3-tiny.cfg", "route joins a 26×26 grid and a 25×25"});
  EXPECT_EQ(darknet_cfg_at_size(t, 608, 608).heads[1].rows(), 38 * 38 * 3);
}

// ---------------------------------------------------------------------------------------------
// weights files

TEST(DarknetWeights, FixtureHasTheExactSizeAndLayout) {
  const TinyModel& m = tiny();
  EXPECT_EQ(fs::file_size(m.weights), 20 + 4 * kTinyFloats);
  const DarknetCfg c = read_darknet_cfg(m.cfg);
  const DarknetHeader h = check_darknet_weights(c, m.weights);
  EXPECT_EQ(h.major, 0);
  EXPECT_EQ(h.minor, 2);
  EXPECT_EQ(h.bytes, 20);
  // Layer 0: 8 biases, then scales (1), means (0), variances (1), then weights within ±1/√27.
  const std::string bytes = test::file_bytes(m.weights);
  auto at = [&](std::size_t i) {
    float v;
    std::memcpy(&v, bytes.data() + 20 + 4 * i, 4);
    return v;
  };
  for (std::size_t i = 0; i < 8; ++i) {
    EXPECT_LE(std::abs(at(i)), 0.1f);
    EXPECT_EQ(at(8 + i), 1.0f);
    EXPECT_EQ(at(16 + i), 0.0f);
    EXPECT_EQ(at(24 + i), 1.0f);
  }
  float wmax = 0;
  for (std::size_t i = 32; i < 248; ++i) wmax = std::max(wmax, std::abs(at(i)));
  EXPECT_LE(wmax, 1 / std::sqrt(27.0f));
  EXPECT_GT(wmax, 0.5f / std::sqrt(27.0f));  // 216 uniform draws: the largest is near the bound
  // The fixed head: zero weights, the given biases.
  const std::string fixed = test::file_bytes(m.fixed_weights);
  float b4, w0;
  std::memcpy(&b4, fixed.data() + 20 + 4 * (248 + 4), 4);
  std::memcpy(&w0, fixed.data() + 20 + 4 * (248 + 57), 4);
  EXPECT_EQ(b4, 3.0f);
  EXPECT_EQ(w0, 0.0f);
  // Deterministic: the same seed writes the same bytes.
  test::TempDir tmp;
  write_darknet_fixture_weights(c, tmp / "again.weights");
  EXPECT_EQ(sha256_file_hex(tmp / "again.weights"), sha256_file_hex(m.weights));
}

TEST(DarknetWeights, WrongFilesAreNamedWithWhatIsWrong) {
  const TinyModel& m = tiny();
  const DarknetCfg c = read_darknet_cfg(m.cfg);
  const std::string good = test::file_bytes(m.weights);
  const std::string expected = std::to_string(good.size());
  test::TempDir tmp;
  test::write_bytes(tmp / "short.weights", good.substr(0, good.size() - 4));
  expect_data_error([&] { check_darknet_weights(c, tmp / "short.weights"); },
                    {"short.weights", "expected " + expected + " bytes", "has " + std::to_string(good.size() - 4),
                     "4 bytes (1 float) short"});
  test::write_bytes(tmp / "long.weights", good + std::string(4, '\0'));
  expect_data_error([&] { check_darknet_weights(c, tmp / "long.weights"); },
                    {"long.weights", "expected " + expected + " bytes", "4 bytes (1 float) too many"});
  test::write_bytes(tmp / "odd.weights", good + "x");
  expect_data_error([&] { check_darknet_weights(c, tmp / "odd.weights"); }, {"not a whole number of floats"});
  test::write_bytes(tmp / "lfs.weights",
                    "version https://git-lfs.github.com/spec/v1\noid sha256:4bc34b2f7c3d1f6e1d07e8b3d6d8c2b3a4e5f6"
                    "a7b8c9d0e1f2a3b4c5d6e7f8a9b0\nsize 35434956\n");
  expect_data_error([&] { check_darknet_weights(c, tmp / "lfs.weights"); },
                    {"lfs.weights", "Git LFS pointer", "35434956-byte object"});
  test::write_bytes(tmp / "tiny.weights", "abc");
  expect_data_error([&] { check_darknet_weights(c, tmp / "tiny.weights"); }, {"3 bytes: too short"});
  std::string transposed = good;
  const std::int32_t big = 1001;
  std::memcpy(transposed.data(), &big, 4);
  test::write_bytes(tmp / "transposed.weights", transposed);
  expect_data_error([&] { check_darknet_weights(c, tmp / "transposed.weights"); }, {"version 1001.2"});
  EXPECT_THROW(check_darknet_weights(c, tmp / "absent.weights"), MissingInput);
  // A wrong SHA-256 in a manifest.
  ModelManifest mf;
  mf.file = tmp / "model.json";
  mf.cfg = m.cfg;
  mf.weights = m.weights;
  mf.sha256["weights"] = std::string(64, '0');
  expect_data_error([&] { verify_model_files(mf); },
                    {m.weights.string(), "SHA-256 is " + sha256_file_hex(m.weights), "says " + std::string(64, '0')});
  mf.sha256["weights"] = sha256_file_hex(m.weights);
  EXPECT_NO_THROW(verify_model_files(mf));
}

// ---------------------------------------------------------------------------------------------
// OpenCV loading and head shapes

TEST(DetectorLoad, TinyFixtureRunsForward) {
  Detector d = Detector::from_darknet(tiny().cfg, tiny().weights);
  EXPECT_EQ(d.classes().size(), 14u);
  EXPECT_EQ(d.input_width(), 64);
  const auto shapes = d.output_shapes();
  ASSERT_EQ(shapes.size(), 1u);
  EXPECT_EQ(shapes[0], (std::vector<int>{16 * 16 * 3, 5 + 14}));
}

TEST(DetectorLoad, Yolov3TinyFixtureGivesTheTwoHeads) {
  JISHOU_REQUIRE_SHARED(shared);
  test::TempDir tmp;
  const fs::path cfg = shared / "data/darknet-yolo-cfg/yolov3-tiny.cfg";
  const DarknetCfg c = read_darknet_cfg(cfg);
  write_darknet_fixture_weights(c, tmp / "yolov3-tiny.weights");
  EXPECT_EQ(fs::file_size(tmp / "yolov3-tiny.weights"), 35'434'956u);
  // The 80 COCO classes are not detector classes: the low-level constructor takes any labels.
  ModelManifest m;
  m.file = cfg;
  m.cfg = cfg;
  m.weights = tmp / "yolov3-tiny.weights";
  for (int i = 0; i < c.classes; ++i) m.classes.push_back("coco" + std::to_string(i));
  Detector d(m);
  EXPECT_EQ(d.output_shapes(), (std::vector<std::vector<int>>{{507, 5 + c.classes}, {2028, 5 + c.classes}}));
  DetectorSettings s;
  s.input_size = 608;
  Detector d608(m, s);
  EXPECT_EQ(d608.output_shapes(), (std::vector<std::vector<int>>{{19 * 19 * 3, 85}, {38 * 38 * 3, 85}}));
  s.input_size = 400;
  EXPECT_THROW(Detector(m, s), UsageError);  // 400 px: the route joins 26×26 and 25×25
}

TEST(DetectorLoad, OpenCvExceptionsBecomeDataErrors) {
  test::TempDir tmp;
  // A route to a layer that does not exist: OpenCV 4.6 throws std::out_of_range, not cv::Exception.
  const std::string bad = std::string(kTinyCfg) + "\n[route]\nlayers=-9\n";
  write_text_atomic(tmp / "bad.cfg", bad);
  expect_data_error([&] { read_darknet_with_opencv(tmp / "bad.cfg", tiny().weights); },
                    {"bad.cfg", "OpenCV could not read the Darknet network", "std::out_of_range"});
  // The detector's own check names the line first.
  expect_data_error([&] { Detector::from_darknet(tmp / "bad.cfg", tiny().weights); }, {"bad.cfg:32:", "layer -9"});
  // An LFS pointer passed straight to OpenCV: its cryptic message, still a DataError naming the cfg.
  test::write_bytes(tmp / "lfs.weights", "version https://git-lfs.github.com/spec/v1\nsize 761\n");
  expect_data_error([&] { read_darknet_with_opencv(tiny().cfg, tmp / "lfs.weights"); }, {"tiny.cfg", "OpenCV could not"});
  expect_data_error([&] { Detector::from_darknet(tiny().cfg, tmp / "lfs.weights"); }, {"lfs.weights", "Git LFS pointer"});
}

// ---------------------------------------------------------------------------------------------
// end to end through OpenCV with the fixed head: known boxes

TEST(DetectorLoad, FixedHeadGivesKnownBoxesThroughOpenCv) {
  Detector d = Detector::from_darknet(tiny().cfg, tiny().fixed_weights);
  // 128×64 image: letterboxed at scale 0.5 into 64×32, padded 16 rows above and below.
  const cv::Mat img(64, 128, CV_8UC3, cv::Scalar(40, 90, 200));
  const ImageBoxes r = d.detect(img, "wide.png");
  EXPECT_EQ(r.classes.size(), 14u);
  // Head: 16×16 cells of 4 input px; box centre (gx + 0.5)·4, (gy + 0.5)·4, size 2.5 × 3.5 px.
  // Cells with gy 0-3 and 12-15 fall in the padding: their boxes lie outside the image.
  ASSERT_EQ(r.boxes.size(), 16u * 8u);
  // Float32 fractions of the input: each coordinate within a few 2^-24 of 64 px, then ×2 to the
  // image; 1e-4 px is well above that and far below any real offset.
  const double tol = 1e-4;
  std::set<std::pair<int, int>> cells;
  for (const auto& b : r.boxes) {
    EXPECT_EQ(b.image, "wide.png");
    EXPECT_EQ(b.cls, kFixedClass);
    // OpenCV's class columns are objectness × p(class) already.
    EXPECT_NEAR(b.confidence, kFixedScore, 1e-6);
    ASSERT_EQ(b.scores.size(), 14u);
    for (int c = 0; c < 14; ++c) {
      if (c == kFixedClass) continue;
      EXPECT_EQ(b.scores[std::size_t(c)], 0.0) << "OpenCV zeroes scores ≤ 0.2";
    }
    const double cx_in = (b.x0 + b.x1) / 2 * 0.5, cy_in = (b.y0 + b.y1) / 2 * 0.5 + 16;
    const int gx = int(std::floor(cx_in / 4)), gy = int(std::floor(cy_in / 4));
    cells.insert({gx, gy});
    EXPECT_NEAR(cx_in, (gx + 0.5) * 4, tol);
    EXPECT_NEAR(cy_in, (gy + 0.5) * 4, tol);
    EXPECT_NEAR(b.x1 - b.x0, 2 * 2.5, tol);
    EXPECT_NEAR(b.y1 - b.y0, 2 * 3.5, tol);
    EXPECT_GE(gy, 4);
    EXPECT_LE(gy, 11);
  }
  EXPECT_EQ(cells.size(), 128u);
  // Ordered by score (all equal), then x0, then y0.
  for (std::size_t i = 1; i < r.boxes.size(); ++i)
    EXPECT_TRUE(r.boxes[i - 1].x0 < r.boxes[i].x0 ||
                (r.boxes[i - 1].x0 == r.boxes[i].x0 && r.boxes[i - 1].y0 < r.boxes[i].y0));
  // Above the score, nothing is left.
  DetectorSettings s;
  s.conf_threshold = kFixedScore + 1e-3;
  EXPECT_TRUE(Detector::from_darknet(tiny().cfg, tiny().fixed_weights, {}, s).detect(img, "x").boxes.empty());
}

// JPEG bytes with an EXIF APP1 segment saying "rotate 90° clockwise" (orientation 6) after SOI.
std::string with_exif_orientation_6(const std::vector<unsigned char>& jpeg) {
  const unsigned char tiff[] = {'I', 'I', 42, 0, 8, 0, 0, 0,          // little-endian TIFF, IFD at 8
                                1, 0,                                // one entry
                                0x12, 0x01, 3, 0, 1, 0, 0, 0, 6, 0, 0, 0,  // 0x0112 SHORT 1: 6
                                0, 0, 0, 0};                         // no next IFD
  std::string app1 = "Exif";
  app1 += std::string(2, '\0');
  app1.append(reinterpret_cast<const char*>(tiff), sizeof tiff);
  const std::size_t len = app1.size() + 2;
  std::string out(reinterpret_cast<const char*>(jpeg.data()), 2);  // FF D8
  out += '\xFF';
  out += '\xE1';
  out += char(len >> 8);
  out += char(len & 0xFF);
  out += app1;
  out.append(reinterpret_cast<const char*>(jpeg.data()) + 2, jpeg.size() - 2);
  return out;
}

TEST(DetectorLoad, ImagesAreReadWithoutExifRotation) {
  test::TempDir tmp;
  std::vector<unsigned char> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", cv::Mat(64, 128, CV_8UC3, cv::Scalar(90, 90, 90)), jpeg));
  test::write_bytes(tmp / "rotated.jpg", with_exif_orientation_6(jpeg));
  // Without IMREAD_IGNORE_ORIENTATION OpenCV turns it into 64 wide × 128 high.
  ASSERT_EQ(cv::imread((tmp / "rotated.jpg").string(), cv::IMREAD_COLOR).cols, 64) << "EXIF crafted wrongly";
  Detector d = Detector::from_darknet(tiny().cfg, tiny().fixed_weights);
  const ImageBoxes r = d.detect_file(tmp / "rotated.jpg");
  ASSERT_EQ(r.boxes.size(), 128u);  // as the 128×64 image above: 16 × 8 cells
  double xmax = 0;
  for (const auto& b : r.boxes) xmax = std::max(xmax, b.x1);
  EXPECT_GT(xmax, 120.0);
  EXPECT_EQ(r.boxes[0].image, "rotated.jpg");
  EXPECT_THROW(d.detect_file(tmp / "absent.jpg"), MissingInput);
  test::write_bytes(tmp / "junk.jpg", "not an image");
  expect_data_error([&] { d.detect_file(tmp / "junk.jpg"); }, {"junk.jpg", "cannot be read as an image"});
}

TEST(DetectorLoad, SameBoxesAtAnyThreadCount) {
  // Random weights: meaningless boxes, but they must not depend on the thread count.
  DetectorSettings one, two;
  one.threads = 1;
  two.threads = 2;
  one.conf_threshold = two.conf_threshold = 0.2;
  Detector d1 = Detector::from_darknet(tiny().cfg, tiny().weights, {}, one);
  Detector d2 = Detector::from_darknet(tiny().cfg, tiny().weights, {}, two);
  cv::Mat img(300, 500, CV_8UC3);
  cv::randu(img, 0, 255);
  const auto a = d1.detect(img, "r"), b = d2.detect(img, "r");
  ASSERT_GT(a.boxes.size(), 10u);  // scores near σ(0)·σ(0) = 0.25: many pass 0.2
  ASSERT_EQ(a.boxes.size(), b.boxes.size());
  for (std::size_t i = 0; i < a.boxes.size(); ++i) {
    EXPECT_EQ(a.boxes[i].x0, b.boxes[i].x0);
    EXPECT_EQ(a.boxes[i].cls, b.boxes[i].cls);
    EXPECT_EQ(a.boxes[i].confidence, b.boxes[i].confidence);
  }
}

// ---------------------------------------------------------------------------------------------
// decoding crafted tensors, letterbox, NMS

TEST(YoloDecode, LetterboxRoundTripOnNonSquareImages) {
  struct Case { int w, h, in; int sw, sh, px, py; };
  for (const Case c : {Case{640, 480, 416, 416, 312, 0, 52}, Case{480, 640, 416, 312, 416, 52, 0},
                       Case{1000, 333, 608, 608, 202, 0, 203}, Case{64, 64, 64, 64, 64, 0, 0}}) {
    SCOPED_TRACE(c.w * 10000 + c.h);
    const Letterbox lb = make_letterbox(c.w, c.h, c.in, c.in);
    EXPECT_EQ(lb.scaled_width, c.sw);
    EXPECT_EQ(lb.scaled_height, c.sh);
    EXPECT_EQ(lb.pad_x, c.px);
    EXPECT_EQ(lb.pad_y, c.py);
    // Image corners land on the corners of the scaled image inside the input.
    EXPECT_DOUBLE_EQ(lb.to_input_x(0), c.px);
    EXPECT_DOUBLE_EQ(lb.to_input_y(c.h), c.py + c.sh);
    EXPECT_DOUBLE_EQ(lb.to_image_x(c.px + c.sw), c.w);
    for (double f : {0.0, 0.123, 0.5, 0.987, 1.0}) {
      EXPECT_NEAR(lb.to_image_x(lb.to_input_x(f * c.w)), f * c.w, 1e-9);
      EXPECT_NEAR(lb.to_image_y(lb.to_input_y(f * c.h)), f * c.h, 1e-9);
    }
  }
  EXPECT_THROW(make_letterbox(0, 10, 416, 416), UsageError);
}

// One decoded row (cx, cy, w, h as fractions of the input) for an image-pixel box.
std::vector<float> row_for(const Letterbox& lb, double x0, double y0, double x1, double y1, float obj,
                           std::vector<float> cls) {
  const double ix0 = lb.to_input_x(x0), ix1 = lb.to_input_x(x1), iy0 = lb.to_input_y(y0), iy1 = lb.to_input_y(y1);
  std::vector<float> r = {float((ix0 + ix1) / 2 / lb.input_width), float((iy0 + iy1) / 2 / lb.input_height),
                          float((ix1 - ix0) / lb.input_width), float((iy1 - iy0) / lb.input_height), obj};
  r.insert(r.end(), cls.begin(), cls.end());
  return r;
}

TEST(YoloDecode, RowsDecodeToTheBoxesTheyWereMadeFrom) {
  for (const auto& [w, h] : {std::pair{640, 480}, std::pair{480, 640}}) {
    SCOPED_TRACE(w);
    const Letterbox lb = make_letterbox(w, h, 416, 416);
    // Float32 fractions: 2^-24 relative, i.e. ≤ 416 · 2^-24 input px per value; cx ± w/2 sums two,
    // then ÷ scale (0.65) to image pixels.
    const double tol = 4 * 416 * std::ldexp(1.0, -24) / 0.65;
    std::vector<float> data;
    for (const auto& r : {row_for(lb, 100, 50, 300, 200, 0.9f, {0.1f, 0.8f, 0.05f}),
                          row_for(lb, 10.5, 20.25, 30.75, 470.5, 0.7f, {0.6f, 0.0f, 0.0f}),
                          row_for(lb, 0, 0, 1, 1, 0.9f, {0.1f, 0.1f, 0.1f})})  // scores below 0.25
      data.insert(data.end(), r.begin(), r.end());
    std::vector<BoxCandidate> out;
    decode_rows(data, 3, 3, RowScores::times_objectness, lb, 0.25, out);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_NEAR(out[0].x0, 100, tol);
    EXPECT_NEAR(out[0].y0, 50, tol);
    EXPECT_NEAR(out[0].x1, 300, tol);
    EXPECT_NEAR(out[0].y1, 200, tol);
    EXPECT_EQ(out[0].cls, 1);
    EXPECT_FLOAT_EQ(float(out[0].score), 0.8f);
    EXPECT_NEAR(out[1].x0, 10.5, tol);
    EXPECT_NEAR(out[1].y1, 470.5, tol);
    EXPECT_EQ(out[1].cls, 0);
    // The same rows read as p(class): scores are objectness × p(class).
    out.clear();
    decode_rows(data, 3, 3, RowScores::class_probability, lb, 0.25, out);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_NEAR(out[0].score, 0.9 * 0.8, 1e-6);
    EXPECT_NEAR(out[0].scores[0], 0.9 * 0.1, 1e-6);
    EXPECT_NEAR(out[1].score, 0.7 * 0.6, 1e-6);
  }
}

TEST(YoloDecode, ThresholdClampAndPadding) {
  const Letterbox lb = make_letterbox(640, 480, 416, 416);  // pad_y = 52
  std::vector<float> data;
  for (const auto& r : {row_for(lb, 100, 100, 200, 200, 1.0f, {0.5f}),            // exactly at 0.5: dropped
                        row_for(lb, 100, 100, 200, 200, 1.0f, {0.5001f}),         // just above: kept
                        row_for(lb, -50, 400, 100, 560, 1.0f, {0.9f}),            // crosses the corner: clamped
                        row_for(lb, 100, -70, 200, -10, 1.0f, {0.9f})})           // in the top padding: dropped
    data.insert(data.end(), r.begin(), r.end());
  std::vector<BoxCandidate> out;
  decode_rows(data, 4, 1, RowScores::times_objectness, lb, 0.5, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_NEAR(out[0].score, 0.5001, 1e-6);
  EXPECT_EQ(out[1].x0, 0.0);
  EXPECT_EQ(out[1].y1, 480.0);
  EXPECT_NEAR(out[1].x1, 100, 1e-3);
  // A NaN row is dropped, not kept with a NaN box.
  std::vector<float> nan_row = {NAN, 0.5f, 0.1f, 0.1f, 1.0f, 0.9f};
  out.clear();
  decode_rows(nan_row, 1, 1, RowScores::times_objectness, lb, 0.25, out);
  EXPECT_TRUE(out.empty());
  EXPECT_THROW(decode_rows(nan_row, 2, 1, RowScores::times_objectness, lb, 0.25, out), UsageError);
}

TEST(YoloDecode, RawHeadTensorWithAnchors) {
  // [1, 3·(5+2), 2, 3] for a 96×64 input: stride 32 both ways; one strong cell, anchor 1, (gy 1, gx 2).
  const int A = 3, C = 2, H = 2, W = 3;
  const std::size_t fields = 5 + C, plane = H * W;
  std::vector<float> t(A * fields * plane, -12.0f);  // σ(-12) ≈ 6e-6: nothing else passes
  auto set = [&](int a, int k, int gy, int gx, double v) { t[(a * fields + k) * plane + gy * W + gx] = float(v); };
  set(1, 0, 1, 2, 0.0);            // σ = 0.5
  set(1, 1, 1, 2, logit(0.25));    // σ = 0.25
  set(1, 2, 1, 2, std::log(2.0));  // w = 2 · anchor
  set(1, 3, 1, 2, 0.0);            // h = anchor
  set(1, 4, 1, 2, logit(0.9));     // objectness 0.9
  set(1, 5, 1, 2, logit(0.2));
  set(1, 6, 1, 2, logit(0.7));
  const std::array<float, 2> anchors[] = {{10, 13}, {16, 30}, {33, 23}};
  const Letterbox lb = make_letterbox(96, 64, 96, 64);  // no scaling: input pixels are image pixels
  std::vector<BoxCandidate> out;
  decode_raw_head(t, H, W, C, anchors, lb, 0.25, out);
  ASSERT_EQ(out.size(), 1u);
  // cx = (2 + 0.5)·32 = 80, cy = (1 + 0.25)·32 = 40, w = 32, h = 30; float logits: 1e-5 relative.
  EXPECT_NEAR(out[0].x0, 80 - 16, 1e-3);
  EXPECT_NEAR(out[0].x1, 80 + 16, 1e-3);
  EXPECT_NEAR(out[0].y0, 40 - 15, 1e-3);
  EXPECT_NEAR(out[0].y1, 40 + 15, 1e-3);
  EXPECT_EQ(out[0].cls, 1);
  EXPECT_NEAR(out[0].score, 0.9 * 0.7, 1e-6);
  EXPECT_NEAR(out[0].scores[0], 0.9 * 0.2, 1e-6);
  // Letterboxed: the same tensor on a 192×128 image (scale 0.5) gives the box at twice the size.
  out.clear();
  decode_raw_head(t, H, W, C, anchors, make_letterbox(192, 128, 96, 64), 0.25, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR(out[0].x0, 2 * (80 - 16), 2e-3);
  EXPECT_NEAR(out[0].y1, 2 * (40 + 15), 2e-3);
}

BoxCandidate box(double x0, double y0, double x1, double y1, int cls, double score) {
  BoxCandidate c;
  c.x0 = x0;
  c.y0 = y0;
  c.x1 = x1;
  c.y1 = y1;
  c.cls = cls;
  c.score = score;
  return c;
}

TEST(YoloNms, ClassAwareGreedy) {
  // One class: the weaker of two boxes with IoU 0.81 goes.
  auto kept = class_nms({box(0, 0, 10, 10, 0, 0.6), box(1, 0, 11, 10, 0, 0.9)}, 0.45);
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_EQ(kept[0].score, 0.9);
  // Different classes on the same place: both stay.
  kept = class_nms({box(0, 0, 10, 10, 0, 0.6), box(0, 0, 10, 10, 1, 0.9)}, 0.45);
  EXPECT_EQ(kept.size(), 2u);
  // IoU exactly 0.5 ([0,3]×[0,1] and [1,4]×[0,1]: 2 / 4): kept at threshold 0.5, gone below it.
  EXPECT_EQ(box_iou(box(0, 0, 3, 1, 0, 1), box(1, 0, 4, 1, 0, 1)), 0.5);
  EXPECT_EQ(class_nms({box(0, 0, 3, 1, 0, 0.9), box(1, 0, 4, 1, 0, 0.8)}, 0.5).size(), 2u);
  EXPECT_EQ(class_nms({box(0, 0, 3, 1, 0, 0.9), box(1, 0, 4, 1, 0, 0.8)}, 0.49).size(), 1u);
  // Greedy against kept boxes only: A suppresses B, B would have suppressed C, C stays.
  kept = class_nms({box(0, 0, 10, 10, 0, 0.9), box(4, 0, 14, 10, 0, 0.8), box(8, 0, 18, 10, 0, 0.7)}, 0.4);
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_EQ(kept[1].x0, 8);
  // Empty and disjoint boxes have IoU 0.
  EXPECT_EQ(box_iou(box(0, 0, 1, 1, 0, 1), box(2, 2, 3, 3, 0, 1)), 0.0);
}

TEST(YoloNms, DeterministicOrderWhateverTheInputOrder) {
  std::vector<BoxCandidate> in = {box(5, 0, 8, 3, 1, 0.7), box(0, 0, 3, 3, 0, 0.7), box(0, 5, 3, 8, 0, 0.7),
                               box(20, 0, 23, 3, 2, 0.9), box(40, 0, 43, 3, 0, 0.5), box(0, 0, 3, 3, 1, 0.7)};
  const auto first = class_nms(in, 0.45);
  ASSERT_EQ(first.size(), 6u);
  // Score descending, then x0, y0, x1, y1, class.
  EXPECT_EQ(first[0].score, 0.9);
  EXPECT_EQ(first[1].x0, 0);
  EXPECT_EQ(first[1].y0, 0);
  EXPECT_EQ(first[1].cls, 0);
  EXPECT_EQ(first[2].cls, 1);
  EXPECT_EQ(first[3].y0, 5);
  EXPECT_EQ(first[4].x0, 5);
  EXPECT_EQ(first[5].score, 0.5);
  // Every input order (720 permutations) gives the same output.
  auto key = [](const BoxCandidate& a, const BoxCandidate& b) {
    return std::tie(a.score, a.x0, a.y0, a.cls) < std::tie(b.score, b.x0, b.y0, b.cls);
  };
  std::sort(in.begin(), in.end(), key);
  int orders = 0;
  do {
    const auto again = class_nms(in, 0.45);
    ASSERT_EQ(again.size(), first.size());
    for (std::size_t i = 0; i < first.size(); ++i) {
      EXPECT_EQ(again[i].x0, first[i].x0);
      EXPECT_EQ(again[i].y0, first[i].y0);
      EXPECT_EQ(again[i].cls, first[i].cls);
    }
    ++orders;
  } while (std::next_permutation(in.begin(), in.end(), key));
  EXPECT_EQ(orders, 720);
}

// ---------------------------------------------------------------------------------------------
// an ONNX model with a raw head, written here in protobuf wire format

// Protobuf fields as ONNX's onnx.proto numbers them (varint = wire 0, bytes / messages = wire 2).
struct Pb {
  std::string s;
  void varint(std::uint64_t v) {
    for (; v >= 0x80; v >>= 7) s += char(v | 0x80);
    s += char(v);
  }
  Pb& num(int field, std::uint64_t v) {
    varint(std::uint64_t(field) << 3);
    varint(v);
    return *this;
  }
  Pb& bytes(int field, std::string_view b) {
    varint(std::uint64_t(field) << 3 | 2);
    varint(b.size());
    s += b;
    return *this;
  }
  Pb& msg(int field, const Pb& m) { return bytes(field, m.s); }
};

Pb onnx_tensor(const std::string& name, const std::vector<std::int64_t>& dims, const std::vector<float>& values) {
  Pb t;
  for (const auto d : dims) t.num(1, std::uint64_t(d));  // dims
  t.num(2, 1);                                           // data_type FLOAT
  t.bytes(8, name);
  t.bytes(9, std::string_view(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(float)));  // raw_data
  return t;
}
Pb onnx_value_info(const std::string& name, const std::vector<std::int64_t>& dims) {
  Pb shape;
  for (const auto d : dims) shape.msg(1, Pb().num(1, std::uint64_t(d)));  // dim { dim_value }
  Pb tensor;
  tensor.num(1, 1).msg(2, shape);  // elem_type FLOAT, shape
  return std::move(Pb().bytes(1, name).msg(2, Pb().msg(1, tensor)));
}
Pb onnx_ints(const std::string& name, std::initializer_list<std::int64_t> v) {
  Pb a;
  a.bytes(1, name).num(20, 7);  // type INTS
  for (const auto x : v) a.num(8, std::uint64_t(x));
  return a;
}

// One Conv (1×1, stride 32, zero weights) from a [1, 3, 64, 96] input: its output [1, 21, 2, 3] is
// the biases at every cell, a raw YOLO head for 3 anchors and 2 classes.
std::string onnx_constant_head(const std::vector<float>& biases) {
  Pb node;
  node.bytes(1, "images").bytes(1, "W").bytes(1, "B").bytes(2, "head").bytes(3, "conv").bytes(4, "Conv");
  node.msg(5, onnx_ints("kernel_shape", {1, 1})).msg(5, onnx_ints("strides", {32, 32}));
  Pb graph;
  graph.msg(1, node).bytes(2, "head");
  graph.msg(5, onnx_tensor("W", {21, 3, 1, 1}, std::vector<float>(21 * 3, 0.0f)));
  graph.msg(5, onnx_tensor("B", {21}, biases));
  graph.msg(11, onnx_value_info("images", {1, 3, 64, 96})).msg(12, onnx_value_info("head", {1, 21, 2, 3}));
  Pb model;
  model.num(1, 7).bytes(2, "jishou-test").msg(7, graph).msg(8, Pb().num(2, 11));  // ir 7, opset 11
  return model.s;
}

TEST(DetectorLoad, OnnxRawHeadThroughOpenCv) {
  test::TempDir tmp;
  std::vector<float> b(21, -12.0f);  // σ(-12) ≈ 6e-6: anchors 0 and 2 give nothing
  const float a1[7] = {0.0f, float(logit(0.25)), float(std::log(2.0)), 0.0f, float(logit(0.9)), float(logit(0.2)),
                       float(logit(0.7))};
  std::copy(a1, a1 + 7, b.begin() + 7);
  test::write_bytes(tmp / "head.onnx", onnx_constant_head(b));
  nlohmann::json j = nlohmann::json::parse(R"({"onnx": "head.onnx", "classes": ["long", "feng"], "input_size": [96, 64],
      "heads": [{"stride": 32, "anchors": [[10, 13], [16, 30], [33, 23]]}]})");
  j["sha256"]["onnx"] = sha256_file_hex(tmp / "head.onnx");
  write_text_atomic(tmp / "onnx.json", j.dump());
  Detector d = Detector::from_manifest(tmp / "onnx.json");
  EXPECT_EQ(d.output_shapes(), (std::vector<std::vector<int>>{{1, 21, 2, 3}}));
  const ImageBoxes r = d.detect(cv::Mat(64, 96, CV_8UC3, cv::Scalar::all(50)), "o.png");
  // Anchor 1 at each of the 2 × 3 cells: centre ((gx + 0.5)·32, (gy + 0.25)·32), 2·16 × 30 px.
  ASSERT_EQ(r.boxes.size(), 6u);
  int matched = 0;
  for (const auto& box : r.boxes) {
    EXPECT_EQ(box.cls, 1);
    EXPECT_NEAR(box.confidence, 0.9 * 0.7, 1e-6);
    EXPECT_NEAR(box.scores[0], 0.9 * 0.2, 1e-6);
    if (std::abs(box.x0 - (2.5 * 32 - 16)) < 1e-3 && std::abs(box.y0 - (1.25 * 32 - 15)) < 1e-3) {
      EXPECT_NEAR(box.x1, 2.5 * 32 + 16, 1e-3);
      EXPECT_NEAR(box.y1, 1.25 * 32 + 15, 1e-3);
      ++matched;
    }
  }
  EXPECT_EQ(matched, 1);
  // A manifest whose head stride does not match the output's grid.
  j["heads"][0]["stride"] = 16;
  write_text_atomic(tmp / "stride.json", j.dump());
  Detector wrong = Detector::from_manifest(tmp / "stride.json");
  expect_data_error([&] { wrong.detect(cv::Mat(64, 96, CV_8UC3, cv::Scalar::all(50)), "o.png"); },
                    {"head.onnx", "stride 32×32", "stride.json"});
  // Not an ONNX file at all.
  test::write_bytes(tmp / "head.onnx", "garbage");
  j.erase("sha256");
  write_text_atomic(tmp / "garbage.json", j.dump());
  expect_data_error([&] { Detector::from_manifest(tmp / "garbage.json"); }, {"head.onnx", "OpenCV could not read the ONNX"});
}

// ---------------------------------------------------------------------------------------------
// manifests and class files

TEST(ModelManifest, ReadsAndChecks) {
  test::TempDir tmp;
  fs::create_directories(tmp / "m");
  fs::copy_file(tiny().cfg, tmp / "m/tiny.cfg");
  fs::copy_file(tiny().fixed_weights, tmp / "m/tiny.weights");
  test::write_bytes(tmp / "m/classes.names", "xianren\n龙\n# a comment\n\nfeng\nshizi\nhaima\ntianma\nxiayu\nsuanni\n"
                                              "xiezhi\ndouniu\nhangshi\nchuishou\nwenshou\ntaoshou\n");
  nlohmann::json j = {{"name", "tiny"},
                      {"cfg", "tiny.cfg"},
                      {"weights", "tiny.weights"},
                      {"classes_file", "classes.names"},
                      {"sha256", {{"weights", sha256_file_hex(tmp / "m/tiny.weights")}}},
                      {"conf_threshold", 0.5}};
  write_text_atomic(tmp / "m/model.json", j.dump());
  const ModelManifest m = read_model_manifest(tmp / "m/model.json");
  EXPECT_EQ(m.cfg, tmp / "m/tiny.cfg");
  EXPECT_EQ(m.classes.size(), 14u);
  EXPECT_EQ(m.classes[1], "long");
  EXPECT_DOUBLE_EQ(m.conf_threshold, 0.5);
  Detector d = Detector::from_manifest(tmp / "m/model.json");
  EXPECT_DOUBLE_EQ(d.conf_threshold(), 0.5);
  EXPECT_EQ(d.detect(cv::Mat(64, 64, CV_8UC3, cv::Scalar::all(0)), "a.png").boxes.size(), 256u);

  auto bad = [&](nlohmann::json changed, std::initializer_list<std::string> needles) {
    SCOPED_TRACE(changed.dump());
    expect_data_error([&] { parse_model_manifest(changed, "model.json", tmp / "m"); }, needles);
  };
  nlohmann::json k = j;
  k["colour"] = 1;
  bad(k, {"model.json", "unknown key 'colour'"});
  k = j;
  k.erase("classes_file");
  k["classes"] = {"xianren", "person"};
  bad(k, {"model.json", "'person' is not a detector class label"});
  k["classes"] = {"long", "龙"};
  bad(k, {"class 'long' is listed twice"});
  k = j;
  k["onnx"] = "x.onnx";
  bad(k, {"either 'cfg' + 'weights' or 'onnx'"});
  k = j;
  k.erase("weights");
  k.erase("sha256");
  bad(k, {"needs both 'cfg' and 'weights'"});
  k = j;
  k["sha256"] = {{"weights", "abc"}};
  bad(k, {"64 hex digits"});
  k = j;
  k["conf_threshold"] = 1.5;
  bad(k, {"'conf_threshold' must be a number in [0, 1]"});
  k = nlohmann::json::parse(R"({"onnx": "m.onnx", "classes": ["long"], "input_size": 640})");
  bad(k, {"needs 'heads'"});
  k["heads"] = nlohmann::json::parse(R"([{"stride": 32, "anchors": [[116, 90], [0, 198]]}])");
  bad(k, {"heads[0] anchors must be [w, h] pairs of positive numbers"});

  // A class count other than the network's, and a changed weights file.
  k = j;
  k.erase("classes_file");
  k["classes"] = {"long", "feng", "shizi"};
  write_text_atomic(tmp / "m/three.json", k.dump());
  expect_data_error([&] { Detector::from_manifest(tmp / "m/three.json"); }, {"tiny.cfg", "14 classes", "names 3"});
  fs::copy_file(tiny().weights, tmp / "m/tiny.weights", fs::copy_options::overwrite_existing);
  expect_data_error([&] { Detector::from_manifest(tmp / "m/model.json"); }, {"tiny.weights", "SHA-256 is"});
}

TEST(ModelManifest, ClassFiles) {
  test::TempDir tmp;
  test::write_bytes(tmp / "coco.names", "person\nbicycle\n");
  expect_data_error([&] { read_class_file(tmp / "coco.names"); }, {"coco.names:1:", "'person' is not a detector class"});
  test::write_bytes(tmp / "order.txt", "0 xianren\n2 feng\n");
  expect_data_error([&] { read_class_file(tmp / "order.txt"); }, {"order.txt:2:", "index 2 out of order (expected 1)"});
  test::write_bytes(tmp / "empty.txt", "# nothing\n");
  expect_data_error([&] { read_class_file(tmp / "empty.txt"); }, {"no class labels"});
  EXPECT_THROW(read_class_file(tmp / "absent.txt"), MissingInput);
  JISHOU_REQUIRE_SHARED(shared);
  const auto labels = read_class_file(shared / "data/ridge-beast-annotations/classes.txt");
  ASSERT_EQ(labels.size(), detector_classes().size());
  for (std::size_t i = 0; i < labels.size(); ++i) EXPECT_EQ(labels[i], detector_classes()[i].label);
}

// ---------------------------------------------------------------------------------------------
// the CLI

// The path in single quotes for the shell (built by appending: GCC 12 -O3 reports a false
// -Wrestrict on `"'" + std::string&&`).
std::string q(const fs::path& p) {
  std::string s = "'";
  s += p.string();
  s += '\'';
  return s;
}

TEST(DetectCli, FixtureModelOnAGeneratedImage) {
  test::TempDir tmp;
  ASSERT_TRUE(cv::imwrite((tmp / "photo.png").string(), cv::Mat(64, 128, CV_8UC3, cv::Scalar(30, 60, 90))));
  const std::string model = " --cfg " + q(tiny().cfg) + " --weights " + q(tiny().fixed_weights);
  const auto r = test::run_cli("detect " + q(tmp / "photo.png") + model + " --json --out " + q(tmp / "boxes.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const ImageBoxes printed = image_boxes_from_json(nlohmann::json::parse(r.out), "stdout");
  ASSERT_EQ(printed.boxes.size(), 128u);  // the fixed head: 16 × 8 cells inside the image
  EXPECT_EQ(printed.classes[std::size_t(printed.boxes[0].cls)], "tianma");
  EXPECT_NEAR(printed.boxes[0].confidence, kFixedScore, 1e-6);
  EXPECT_EQ(printed.boxes[0].image, "photo.png");
  const ImageBoxes written = read_image_boxes(tmp / "boxes.json");
  EXPECT_EQ(written.boxes.size(), 128u);
  EXPECT_EQ(nlohmann::json::parse(r.out)["detector"]["input_size"], nlohmann::json({64, 64}));
  // The table, names relative to --images-dir, and a tighter NMS that changes nothing here.
  fs::create_directories(tmp / "photos/a");
  fs::copy_file(tmp / "photo.png", tmp / "photos/a/p 1.png");
  const auto t = test::run_cli("detect " + q(tmp / "photos/a/p 1.png") + model + " --images-dir " + q(tmp / "photos") +
                               " --nms 0.1 --conf 0.5");
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_NE(t.out.find("a/p 1.png: 128 boxes"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("tianma    天马"), std::string::npos) << t.out;
}

TEST(DetectCli, DemoPhotoWithYolov3TinyRidgeFixture) {
  JISHOU_REQUIRE_SHARED(shared);
  test::TempDir tmp;
  // yolov3-tiny retargeted to the 14 classes, random weights: the boxes mean nothing; the run must
  // work on the real 3622×1820 photo and print valid image-boxes JSON.
  const std::string text = read_file(shared / "data/darknet-yolo-cfg/yolov3-tiny.cfg");
  write_text_atomic(tmp / "ridge.cfg", retarget_darknet_cfg(text, "yolov3-tiny.cfg", 14));
  write_darknet_fixture_weights(read_darknet_cfg(tmp / "ridge.cfg"), tmp / "ridge.weights");
  const auto r = test::run_cli("detect " + q(shared / "data/ridge-beast-annotations/demo.jpg") + " --cfg " +
                               q(tmp / "ridge.cfg") + " --weights " + q(tmp / "ridge.weights") + " --json --conf 0.2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const ImageBoxes b = image_boxes_from_json(nlohmann::json::parse(r.out), "stdout");
  EXPECT_EQ(b.classes.size(), 14u);
  for (const auto& box : b.boxes) {
    EXPECT_EQ(box.image, "demo.jpg");
    EXPECT_GE(box.x0, 0);
    EXPECT_LE(box.x1, 3622);
    EXPECT_LE(box.y1, 1820);
  }
}

TEST(DetectCli, BadModelPathsAndFiles) {
  test::TempDir tmp;
  ASSERT_TRUE(cv::imwrite((tmp / "p.png").string(), cv::Mat(32, 32, CV_8UC3, cv::Scalar::all(0))));
  const std::string img = q(tmp / "p.png");
  auto expect = [](const test::CliResult& r, int code, const std::string& needle) {
    EXPECT_EQ(r.exit_code, code) << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  };
  expect(test::run_cli("detect " + img + " --model " + q(tmp / "absent.json")), 66, "absent.json");
  expect(test::run_cli("detect " + img + " --cfg " + q(tiny().cfg) + " --weights " + q(tmp / "absent.weights")), 66,
         "absent.weights");
  const std::string good = test::file_bytes(tiny().weights);
  test::write_bytes(tmp / "cut.weights", good.substr(0, good.size() / 2));
  expect(test::run_cli("detect " + img + " --cfg " + q(tiny().cfg) + " --weights " + q(tmp / "cut.weights")), 65,
         "cut.weights: expected");
  write_text_atomic(tmp / "bad.cfg", "[net]\nwidth=64\n[convolutional]\nsize=3\nfilters=x\n");
  expect(test::run_cli("detect " + img + " --cfg " + q(tmp / "bad.cfg") + " --weights " + q(tiny().weights)), 65,
         "bad.cfg:5: 'filters' must be an integer");
  // Bad manifests, missing images and unreadable ones are named the same way (see the tests above
  // for the messages); each CLI start costs ~0.7 s, so only the exit-code mapping is checked here.
  EXPECT_EQ(test::run_cli("detect " + img).exit_code, 2);  // no model
}

}  // namespace
}  // namespace jishou
