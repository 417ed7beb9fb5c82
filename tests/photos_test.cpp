// The photo path end to end: `jishou synth --photos` (rendered photos, COLMAP poses, image boxes
// from the projected truth), then `jishou run` taking photos + image boxes to 3D regions and
// through the confidence rule; the issue's goals measured against the truth.
#include <gtest/gtest.h>

#include <map>
#include <set>
#include <nlohmann/json.hpp>

#include "detection/cameras.hpp"
#include "detection/darknet_cfg.hpp"
#include "synth/darknet_fixture.hpp"
#include "synth/truth.hpp"
#include "detection/image_box_io.hpp"
#include "library/atomic_file.hpp"
#include "library/catalogue.hpp"
#include "synth/starter_library.hpp"
#include "scheduler/building_input.hpp"
#include "scheduler/photo_input.hpp"
#include "test_support.hpp"

namespace jishou {
namespace {
namespace fs = std::filesystem;
using Eigen::Vector3d;
using test::run_cli;
using test::TempDir;

// A small building (flush gable, grade 1, no tile ends: 14 components) with photos, and its run.
class Photos : public ::testing::Test {
 protected:
  // Made once for all of this file's test processes (test::shared_fixture); the tests only read it.
  static void SetUpTestSuite() {
    const auto f = test::shared_fixture("photos", [](const fs::path& d) -> std::string {
      const std::string e = test::run_cli_step("synth --roof-type SF --grade 1 --seed 11 --no-tile-ends --false-positives 1 --id hall "
                                               "--photos --out '" + (d / "hall").string() + "' --json", d / "synth.json");
      if (!e.empty()) return e;
      return test::run_cli_step("run '" + (d / "hall").string() + "' --out '" + (d / "out").string() + "' --threads 2 --json",
                                d / "summary.json");
    });
    ASSERT_EQ(f.error, "");
    dir_ = f.dir;
    synth_ = nlohmann::json::parse(read_file(dir_ / "synth.json"));
    summary_ = nlohmann::json::parse(read_file(dir_ / "summary.json"));
  }
  static fs::path building() { return dir_ / "hall"; }
  static fs::path out() { return dir_ / "out"; }
  static fs::path dir_;
  static nlohmann::json synth_, summary_;
};
fs::path Photos::dir_;
nlohmann::json Photos::synth_, Photos::summary_;

// Centre of a truth component's template box, placed by its T (full coordinates).
Vector3d truth_centre(const Library& lib, const TruthComponent& t) {
  const Mesh m = load_mesh(lib, *lib.find(t.code));
  const auto [lo, hi] = m.local_bounds();
  const Vector3d c = m.origin + 0.5 * (lo + hi).cast<double>();
  return t.T.topLeftCorner<3, 3>() * c + t.T.topRightCorner<3, 1>();
}

TEST_F(Photos, SynthPhotosAgreeWithTheirPosesAndTruth) {
  ASSERT_GT(synth_.value("photos", 0), 8);  // the overview ring and close views
  const CameraSet cams = read_cameras(building() / "sparse", building() / "images");
  EXPECT_EQ(int(cams.images.size()), synth_["photos"].get<int>());
  for (const auto& im : cams.images) {
    const Camera& c = cams.camera_of(im);
    EXPECT_EQ(stored_image_size(building() / "images" / im.name), std::make_pair(c.width, c.height)) << im.name;
  }
  const ImageBoxes boxes = read_image_boxes(building() / "image_boxes.json");
  EXPECT_EQ(int(boxes.boxes.size()), synth_["image_boxes"].get<int>());
  const auto truth_json = nlohmann::json::parse(read_file(building() / "truth.json"));
  const std::vector<int> box_truth = truth_json.at("image_boxes").get<std::vector<int>>();
  ASSERT_EQ(box_truth.size(), boxes.boxes.size());
  const std::vector<TruthComponent> truth = read_truth(building() / "truth.json");
  const Library lib = starter_library();
  // Every true box holds the projection of its component's centre (poses and renderings agree),
  // allowing for the simulated box noise (3 % of the size per edge) and partial occlusion.
  int inside = 0, n = 0, same_class = 0;
  for (std::size_t b = 0; b < boxes.boxes.size(); ++b) {
    if (box_truth[b] < 0) continue;
    const ImageBox& box = boxes.boxes[b];
    const ImagePose& im = *cams.find(box.image);
    const auto p = project(cams.camera_of(im), im, truth_centre(lib, truth[std::size_t(box_truth[b])]));
    ASSERT_TRUE(p);
    const double gx = 0.15 * (box.x1 - box.x0), gy = 0.15 * (box.y1 - box.y0);
    ++n;
    inside += p->pixel.x() >= box.x0 - gx && p->pixel.x() <= box.x1 + gx && p->pixel.y() >= box.y0 - gy &&
              p->pixel.y() <= box.y1 + gy;
    same_class += boxes.classes[std::size_t(box.cls)] == truth[std::size_t(box_truth[b])].cls;
  }
  ASSERT_GT(n, 20);
  EXPECT_GE(inside, n * 95 / 100) << inside << " of " << n;
  // The simulated detector names the true class first for most boxes (6 % of the components are
  // confused, 12 % have a low confidence but the right class).
  EXPECT_GE(same_class, n * 75 / 100) << same_class << " of " << n;
}

TEST_F(Photos, RunTakesThePhotoPathAndMeetsTheGoals) {
  const auto p = nlohmann::json::parse(read_file(out() / "hall" / "placements.json"));
  ASSERT_TRUE(p.contains("photos"));
  EXPECT_EQ(p["photos"]["source"], "photos+image_boxes");
  for (const auto& c : p["components"]) EXPECT_EQ(c["detection"].get<std::string>()[0], 'p');
  const auto pd = nlohmann::json::parse(read_file(out() / "hall" / "photo_detections.json"));
  const auto truth_json = nlohmann::json::parse(read_file(building() / "truth.json"));
  const std::vector<int> box_truth = truth_json.at("image_boxes").get<std::vector<int>>();
  const std::vector<TruthComponent> truth = read_truth(building() / "truth.json");
  const Library lib = starter_library();
  // Box → merged detection; per true component, the detection holding most of its boxes.
  std::map<std::size_t, std::size_t> det_of_box;
  for (std::size_t d = 0; d < pd["detections"].size(); ++d)
    for (const auto& b : pd["detections"][d]["boxes"]) det_of_box[b.get<std::size_t>()] = d;
  std::map<int, std::map<std::size_t, int>> votes;
  std::set<int> detected;
  for (std::size_t b = 0; b < box_truth.size(); ++b) {
    if (box_truth[b] < 0) continue;
    detected.insert(box_truth[b]);
    if (det_of_box.count(b)) ++votes[box_truth[b]][det_of_box[b]];
  }
  ASSERT_GE(detected.size(), 12u) << "most of the 14 components must be boxed";
  int contained = 0, wrong_with_true_in_top3 = 0, placed = 0;
  std::map<std::string, const nlohmann::json*> outcome;
  for (const auto& c : p["components"]) outcome[c["detection"].get<std::string>()] = &c;
  for (int t : detected) {
    if (!votes.count(t)) continue;  // no box of it got a region
    std::size_t best = 0;
    int most = -1;
    for (const auto& [d, n] : votes[t])
      if (n > most) most = n, best = d;
    const auto& d = pd["detections"][best];
    const Vector3d c = truth_centre(lib, truth[std::size_t(t)]);
    bool in = true;
    for (int a = 0; a < 3; ++a) in = in && c(a) >= d["min"][a].get<double>() && c(a) <= d["max"][a].get<double>();
    contained += in;
    const auto it = outcome.find(d["id"].get<std::string>());
    if (it == outcome.end() || (*it->second)["status"] != "placed") continue;
    ++placed;
    std::set<std::string> top;
    for (const auto& r : d["ranked"]) top.insert(r[0].get<std::string>());
    const std::string placed_cls = (*it->second)["class"];
    if (placed_cls != truth[std::size_t(t)].cls && top.count(truth[std::size_t(t)].cls)) ++wrong_with_true_in_top3;
  }
  // Goal 1: ≥ 95 % of the detected components get a region containing the true component.
  EXPECT_GE(double(contained), 0.95 * double(detected.size())) << contained << " of " << detected.size();
  // Goal 2: with the confidence rule, no wrong type placed where the right one was in the top three.
  EXPECT_EQ(wrong_with_true_in_top3, 0);
  EXPECT_GE(placed, 8) << "the registrations must run on the photo regions";
  // The run's own summary of the same (by region contents) agrees.
  EXPECT_EQ(p["photos"]["truth"]["placed_wrong_class_true_in_top3"], 0);
  EXPECT_GE(p["photos"]["truth"]["covered_by_a_region"].get<int>(), int(detected.size()) * 95 / 100);
  EXPECT_EQ(p["accuracy"]["false_placements"], 0) << p["accuracy"].dump();
  EXPECT_EQ(summary_["status"], "finished");
}

// photos + model: the YOLOv3 detector runs on every photo the poses name (a tiny 14-class
// network with fixture weights: its boxes are meaningless, so this checks the path, not the goals).
TEST_F(Photos, ModelPathRunsTheDetectorOnEveryPhoto) {
  TempDir t;
  fs::copy(building(), t / "b", fs::copy_options::recursive);
  const std::string cfg = "[net]\nwidth=64\nheight=64\nchannels=3\n\n[convolutional]\nbatch_normalize=1\nfilters=8\n"
                          "size=3\nstride=2\npad=1\nactivation=leaky\n\n[maxpool]\nsize=2\nstride=2\n\n[convolutional]\n"
                          "size=1\nstride=1\npad=1\nfilters=57\nactivation=linear\n\n[yolo]\nmask=0,1,2\n"
                          "anchors=10,14,23,27,37,58\nclasses=14\nnum=3\n";
  test::write_bytes(t / "b" / "tiny.cfg", cfg);
  write_darknet_fixture_weights(parse_darknet_cfg(cfg, "tiny.cfg"), t / "b" / "tiny.weights");
  nlohmann::json m = {{"name", "tiny"}, {"cfg", "tiny.cfg"}, {"weights", "tiny.weights"}, {"classes", nlohmann::json::array()},
                      {"conf_threshold", 0.95}};
  for (const auto& c : detector_classes()) m["classes"].push_back(c.label);
  test::write_bytes(t / "b" / "model.json", m.dump());
  // A model takes precedence over the building's image boxes.
  test::write_bytes(t / "b" / "building.toml", read_file(t / "b" / "building.toml") + "model = \"model.json\"\n");
  const auto r = run_cli("run '" + (t / "b").string() + "' --out '" + (t / "out").string() + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto pd = nlohmann::json::parse(read_file(t / "out" / "b" / "photo_detections.json"));
  EXPECT_EQ(pd["source"], "photos+model") << pd.dump().substr(0, 400);
  // The same boxes as `jishou detect` gives on the photos with that manifest.
  const CameraSet cams = read_cameras(t / "b" / "sparse", t / "b" / "images");
  const ImageBoxes direct = detect_images(t / "b" / "model.json", t / "b" / "images", cams);
  EXPECT_EQ(pd["boxes"].get<std::size_t>(), direct.boxes.size()) << pd.dump().substr(0, 400);
}

TEST_F(Photos, InputErrorsNameTheKeyOrFile) {
  TempDir t;
  fs::copy(building(), t / "b", fs::copy_options::recursive);
  const std::string toml = read_file(t / "b" / "building.toml");
  auto run_with = [&](const std::string& text) {
    test::write_bytes(t / "b" / "building.toml", text);
    std::error_code ec;
    fs::remove_all(t / "out", ec);
    return run_cli("run '" + (t / "b").string() + "' --out '" + (t / "out").string() + "'");
  };
  // Image boxes without poses.
  std::string no_cams = toml;
  no_cams.replace(no_cams.find("cameras = \"sparse\"\n"), 19, "");
  auto r = run_with(no_cams);
  EXPECT_EQ(r.exit_code, 65);
  EXPECT_NE(r.err.find("image_boxes"), std::string::npos) << r.err;
  // A manifest that names no model files: the error names the manifest.
  test::write_bytes(t / "b" / "model.json", "{}");
  r = run_with(toml + "model = \"model.json\"\n");
  EXPECT_EQ(r.exit_code, 65);
  EXPECT_NE(r.err.find("model.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no model"), std::string::npos) << r.err;
  // Photos whose stored size differs from their camera (as when a camera was calibrated on
  // EXIF-rotated images) are refused, naming the photo.
  const std::string cams = read_file(t / "b" / "sparse" / "cameras.txt");
  const auto at = cams.find("3 PINHOLE 800 600 ");
  ASSERT_NE(at, std::string::npos) << cams;
  std::string rotated = cams;
  rotated.replace(at, 18, "3 PINHOLE 600 800 ");
  test::write_bytes(t / "b" / "sparse" / "cameras.txt", rotated);
  r = run_with(toml);
  EXPECT_EQ(r.exit_code, 65);
  EXPECT_NE(r.err.find("IMG_"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("EXIF"), std::string::npos) << r.err;
  // A 2D box in the 3D detections file points at the image-boxes file.
  test::write_bytes(t / "b" / "sparse" / "cameras.txt", cams);
  test::write_bytes(t / "b" / "d.json", R"({"detections":[{"class":"long","confidence":0.9,"image_box":[1,2,3,4]}]})");
  std::string three_d = toml.substr(0, toml.find("# photos"));
  three_d.replace(three_d.find("detections.json"), 15, "d.json");
  r = run_with(three_d);
  EXPECT_EQ(r.exit_code, 65);
  EXPECT_NE(r.err.find("image_boxes"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace jishou
