// read_cloud throughput on a 10M-point binary little-endian PLY (float x y z), written once into
// a temp folder. Reports points/s and the machine's core count.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>
#include <thread>
#include <unistd.h>

#include "engine/cloud_io.hpp"
#include "perf/bench_main.hpp"
#include "library/ply.hpp"
#include "library/random.hpp"

namespace {
namespace fs = std::filesystem;

constexpr std::size_t kPoints = 10'000'000;

// The benchmark file, written on first use and removed at exit.
struct BenchFile {
  fs::path dir, file_float, file_double;
  BenchFile() {
    dir = fs::temp_directory_path() / ("jishou-ply-bench-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    file_float = dir / "cloud_float.ply";
    file_double = dir / "cloud_double.ply";
    std::vector<Eigen::Vector3d> pts(kPoints);
    jishou::CounterRng rng(7, 0);
    for (auto& p : pts) p = Eigen::Vector3d(jishou::draw_zyx([&] { return rng.uniform(); }).data()).cwiseProduct(Eigen::Vector3d(50, 50, 20));
    jishou::write_ply(file_float, pts, {}, {});
    for (auto& p : pts) p += Eigen::Vector3d(500000, 4400000, 50);  // survey coordinates need double
    jishou::PlyWriteSettings s;
    s.double_positions = true;
    jishou::write_ply(file_double, pts, {}, {}, s);
  }
  ~BenchFile() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

BenchFile& bench_file() {
  static BenchFile f;
  return f;
}

void run(benchmark::State& state, const fs::path& file) {
  std::size_t n = 0;
  for (auto _ : state) {
    const jishou::Cloud c = jishou::read_cloud(file);
    n = c.size();
    benchmark::DoNotOptimize(c.points.data());
  }
  if (n != kPoints) state.SkipWithError("wrong point count");
  state.SetItemsProcessed(std::int64_t(state.iterations()) * std::int64_t(kPoints));
  state.SetBytesProcessed(std::int64_t(state.iterations()) * std::int64_t(fs::file_size(file)));
  state.counters["points_per_s"] =
      benchmark::Counter(double(state.iterations()) * double(kPoints), benchmark::Counter::kIsRate);
  state.counters["cores"] = double(std::thread::hardware_concurrency());
}

void BM_ReadCloudPlyFloat(benchmark::State& state) { run(state, bench_file().file_float); }
void BM_ReadCloudPlyDoubleSurvey(benchmark::State& state) { run(state, bench_file().file_double); }

}  // namespace

BENCHMARK(BM_ReadCloudPlyFloat)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ReadCloudPlyDoubleSurvey)->Unit(benchmark::kMillisecond)->UseRealTime();
int main(int argc, char** argv) { return jishou::perf::run_benchmarks(argc, argv); }
