// Detector throughput on the CPU: images per second through Detector::detect (letterbox, OpenCV
// dnn forward, decoding, NMS) on the 3622×1820 demo photo, at 416 and 608 px, for YOLOv3-tiny
// and full YOLOv3 retargeted to the 14 ridge-beast classes (shared/data/darknet-yolo-cfg), with
// fixture weights of the exact size (random: the boxes mean nothing, the arithmetic is the same).
// Conf 0.5 keeps random-weight box counts small, as a trained model's would be.
// JISHOU_DETECT_FULL=0 skips full YOLOv3 (a 248 MB weights file is written once). Threads: the
// CPUs granted (JISHOU_DETECT_THREADS overrides).
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "detection/darknet_cfg.hpp"
#include "synth/darknet_fixture.hpp"
#include "detection/detector.hpp"
#include "library/atomic_file.hpp"
#include "library/cpus.hpp"
#include "perf/bench_main.hpp"

namespace {
namespace fs = std::filesystem;

fs::path shared_dir() {
  if (const char* env = std::getenv("JISHOU_SHARED_DIR")) return env;
  return JISHOU_SHARED_DIR_DEFAULT;
}

int threads() {
  if (const char* env = std::getenv("JISHOU_DETECT_THREADS")) return std::max(1, std::atoi(env));
  return jishou::granted_cpus();
}

// Ridge-beast cfgs and fixture weights, written once into a temp folder removed at exit.
struct Models {
  fs::path dir;
  std::map<std::string, std::pair<fs::path, fs::path>> files;  // name → cfg, weights
  cv::Mat photo;
  Models() {
    dir = fs::temp_directory_path() / ("jishou-detector-bench-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const fs::path cfgs = shared_dir() / "data/darknet-yolo-cfg";
    photo = cv::imread((shared_dir() / "data/ridge-beast-annotations/demo.jpg").string(),
                       cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION);
    for (const char* name : {"yolov3-tiny", "yolov3"}) {
      const fs::path src = cfgs / (std::string(name) + ".cfg");
      if (!fs::exists(src)) continue;
      const fs::path cfg = dir / (std::string(name) + "-ridge.cfg");
      const fs::path weights = dir / (std::string(name) + "-ridge.weights");
      jishou::write_text_atomic(cfg, jishou::retarget_darknet_cfg(jishou::read_file(src), src.string(), 14));
      jishou::write_darknet_fixture_weights(jishou::read_darknet_cfg(cfg), weights);
      files[name] = {cfg, weights};
    }
  }
  ~Models() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

Models& models() {
  static Models m;
  return m;
}

void run(benchmark::State& state, const std::string& name) {
  Models& m = models();
  if (!m.files.count(name) || m.photo.empty()) {
    state.SkipWithError("shared/data (darknet-yolo-cfg, ridge-beast-annotations/demo.jpg) not found");
    return;
  }
  jishou::DetectorSettings s;
  s.input_size = int(state.range(0));
  s.conf_threshold = 0.5;
  s.threads = threads();
  jishou::Detector d = jishou::Detector::from_darknet(m.files[name].first, m.files[name].second, {}, s);
  std::size_t boxes = d.detect(m.photo, "demo.jpg").boxes.size();  // warm-up (allocations, kernels)
  for (auto _ : state) {
    const jishou::ImageBoxes b = d.detect(m.photo, "demo.jpg");
    boxes = b.boxes.size();
    benchmark::DoNotOptimize(b.boxes.data());
  }
  state.counters["images_per_s"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["threads"] = double(d.threads());
  state.counters["input_px"] = double(s.input_size);
  state.counters["boxes"] = double(boxes);
}

void BM_DetectYolov3Tiny(benchmark::State& state) { run(state, "yolov3-tiny"); }
void BM_DetectYolov3(benchmark::State& state) {
  const char* full = std::getenv("JISHOU_DETECT_FULL");
  if (full && std::string(full) == "0") {
    state.SkipWithError("JISHOU_DETECT_FULL=0: full YOLOv3 skipped");
    return;
  }
  run(state, "yolov3");
}

}  // namespace

BENCHMARK(BM_DetectYolov3Tiny)->Arg(416)->Arg(608)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_DetectYolov3)->Arg(416)->Arg(608)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);
int main(int argc, char** argv) { return jishou::perf::run_benchmarks(argc, argv); }
