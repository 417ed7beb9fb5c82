// Bad input through the CLI, as a table: each row makes its inputs, runs one command, and checks
// the exit status, a phrase the message must hold, and the files that must (not) be there. A
// night run must never report success over a failure nor substitute one thing for another.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fmt/format.h>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "library/atomic_file.hpp"
#include "tests/test_support.hpp"

namespace {
namespace fs = std::filesystem;
using namespace jishou;

// An ASCII PLY of n points on a small slanted grid (a valid, tiny survey), or of n NaN points.
std::string ply(int n, bool nan = false) {
  std::string s = fmt::format("ply\nformat ascii 1.0\nelement vertex {}\nproperty double x\nproperty double y\n"
                              "property double z\nend_header\n", n);
  for (int i = 0; i < n; ++i)
    s += nan ? "nan nan nan\n" : fmt::format("{} {} {}\n", 500000 + 0.01 * (i % 10), 4400000 + 0.01 * (i / 10), 50 + 0.003 * i);
  return s;
}

void building(const fs::path& dir, const std::string& cloud_bytes, const std::string& detections = "", int grade = 7) {
  fs::create_directories(dir);
  test::write_bytes(dir / "scan.ply", cloud_bytes);
  std::string toml = fmt::format("name = \"hall\"\nroof_type = \"DG\"\ngrade = {}\ncloud = \"scan.ply\"\n", grade);
  if (detections != "none") {  // without detections the roof stage finds them in the cloud
    test::write_bytes(dir / "detections.json", detections.empty() ? R"({"detections": []})" : detections);
    toml += "detections = \"detections.json\"\n";
  }
  test::write_bytes(dir / "building.toml", toml);
}

struct Row {
  std::string name;
  std::function<void(const fs::path&)> make;  // inputs under the folder
  std::string args;                           // each {} = the folder
  int exit_code;
  std::string phrase;                         // in stderr or stdout
  std::function<void(const fs::path&)> check = nullptr;  // more assertions on the outputs
};

std::vector<Row> rows() {
  return {
      {"run: a building whose cloud is empty fails with the reason, exit 65",
       [](const fs::path& t) { building(t / "b", ply(0)); }, "run '{}/b' --out '{}/r'", 65, "holds no usable point",
       [](const fs::path& t) {
         const auto pj = nlohmann::json::parse(read_file(t / "r" / "b" / "placements.json"));
         EXPECT_EQ(pj["status"], "failed");
       }},
      {"run: a cloud without a roof (and no detections) fails with what was found instead, exit 65",
       [](const fs::path& t) { building(t / "b", ply(200), "none"); }, "run '{}/b' --out '{}/r'", 65, "no roof found",
       [](const fs::path& t) {
         const auto pj = nlohmann::json::parse(read_file(t / "r" / "b" / "placements.json"));
         EXPECT_EQ(pj["status"], "failed");
         EXPECT_EQ(pj["detections_from"], "cloud");
         EXPECT_NE(pj["error"].get<std::string>().find("low clutter"), std::string::npos) << pj["error"];
       }},
      {"run: detections given but no roof_type, on a cloud without a roof: they run and the roof stage says why",
       [](const fs::path& t) {
         building(t / "b", ply(200));
         test::write_bytes(t / "b" / "building.toml", "name = \"hall\"\ncloud = \"scan.ply\"\ndetections = \"detections.json\"\n");
       },
       "run '{}/b' --out '{}/r'", 0, "roof stage (for the roof type or grade not given): no roof found", nullptr},
      {"run: a building whose cloud is random bytes fails, exit 65",
       [](const fs::path& t) { building(t / "b", "\x01\x02garbage\xff not a cloud"); }, "run '{}/b' --out '{}/r'", 65,
       "scan.ply", nullptr},
      {"run: a complex with one bad building exits 65, names it, and status says so",
       [](const fs::path& t) {
         building(t / "good", ply(200));
         building(t / "bad", ply(3, true));
         test::write_bytes(t / "complex.toml", "name = \"site\"\nbuildings = [\"good\", \"bad\"]\n");
       },
       "run '{}/complex.toml' --out '{}/r' --json", 65, "building bad failed",
       [](const fs::path& t) {
         const auto st = test::run_cli("status '" + (t / "r").string() + "'");
         EXPECT_EQ(st.exit_code, 65) << st.out << st.err;
         EXPECT_NE(st.out.find("failed: bad:"), std::string::npos) << st.out;
         EXPECT_EQ(nlohmann::json::parse(read_file(t / "r" / "good" / "placements.json"))["status"], "done");
       }},
      {"run: a code the library lacks is skipped, never placed as an alternative",
       [](const fs::path& t) {
         building(t / "b", ply(200),
                  R"({"detections": [{"id": "d0", "code": "DGRDEZS77", "confidence": 0.9,
                      "alternatives": [{"code": "DGRDEZS01", "confidence": 0.5}],
                      "box": {"min": [500000, 4400000, 50], "max": [500000.1, 4400000.2, 50.6]}}]})");
       },
       "run '{}/b' --out '{}/r'", 0, "0 placed",
       [](const fs::path& t) {
         const auto pj = nlohmann::json::parse(read_file(t / "r" / "b" / "placements.json"));
         const auto& c = pj["components"][0];
         EXPECT_EQ(c["status"], "skipped");
         EXPECT_EQ(c["code"], "DGRDEZS77");
         EXPECT_NE(c["reason"].get<std::string>().find("not in the library"), std::string::npos) << c["reason"];
         EXPECT_TRUE(c["tried"].empty());
       }},
      {"run: an even grade is run but said", [](const fs::path& t) { building(t / "b", ply(200), "", 4); },
       "run '{}/b' --out '{}/r'", 0, "grade 4 on a DG roof", nullptr},
      {"run: detections coded for another roof type are run but said",
       [](const fs::path& t) {
         building(t / "b", ply(200),
                  R"({"detections": [{"id": "d0", "code": "SARDEZS02", "confidence": 0.9,
                      "box": {"min": [500000, 4400000, 50], "max": [500000.1, 4400000.2, 50.6]}}]})");
       },
       "run '{}/b' --out '{}/r'", 0, "roof_type DG but 1 of 1 detections' codes are of other roof types", nullptr},
      {"synth: --preset with --complex is refused, nothing written",
       [](const fs::path&) {}, "synth --preset taihemen --complex 3 --out '{}/s'", 2, "excludes",
       [](const fs::path& t) { EXPECT_FALSE(fs::exists(t / "s")); }},
      {"synth: --preset with --seed is refused (the preset fixes its seed)",
       [](const fs::path&) {}, "synth --preset taihemen --seed 5 --out '{}/s'", 2, "excludes",
       [](const fs::path& t) { EXPECT_FALSE(fs::exists(t / "s")); }},
      {"demo: an unknown --code is refused before anything is written",
       [](const fs::path&) {}, "demo --code ZZZ --out '{}/d'", 2, "--code ZZZ: not in the starter library",
       [](const fs::path& t) { EXPECT_FALSE(fs::exists(t / "d")); }},
      {"register: a scan without a usable point exits 65", [](const fs::path& t) { test::write_bytes(t / "s.ply", ply(4, true)); },
       "register --template DGRDEZS01 --scan '{}/s.ply'", 65, "only 0 scan points", nullptr},
      {"bench: a folder without cases exits 66", [](const fs::path& t) { fs::create_directories(t / "none"); },
       "bench '{}/none'", 66, "no registration cases", nullptr},
      // Outputs that cannot be made are 73 (not 75, which Slurm would requeue; not 70, no bug).
      {"run: an --out below a file exits 73 naming it",
       [](const fs::path& t) { building(t / "b", ply(200)); test::write_bytes(t / "file", "x"); },
       "run '{}/b' --out '{}/file/x'", 73, "Not a directory", nullptr},
      {"synth: an --out below a file exits 73", [](const fs::path& t) { test::write_bytes(t / "file", "x"); },
       "synth --roof-type SF --grade 1 --out '{}/file/x'", 73, "Not a directory", nullptr},
      {"library init: a folder below a file exits 73", [](const fs::path& t) { test::write_bytes(t / "file", "x"); },
       "library init '{}/file/lib'", 73, "Not a directory", nullptr},
      {"bench-gen: an --out below a file exits 73", [](const fs::path& t) { test::write_bytes(t / "file", "x"); },
       "bench-gen --out '{}/file/cases' --count 1", 73, "Not a directory", nullptr},
      {"run: a library with a cut mesh stops the run before any work, exit 65",
       [](const fs::path& t) {
         building(t / "b", ply(200));
         ASSERT_EQ(test::run_cli("library init '" + (t / "lib").string() + "'").exit_code, 0);
         const fs::path mesh = fs::directory_iterator(t / "lib" / "meshes")->path();
         const std::string bytes = read_file(mesh);
         test::write_bytes(mesh, bytes.substr(0, bytes.size() / 2));
       },
       "run '{}/b' --out '{}/r' --library '{}/lib'", 65, "library refused (1 problem;",
       [](const fs::path& t) { EXPECT_FALSE(fs::exists(t / "r" / "ledger.sqlite")); }},
      // Never over files a command did not make.
      {"run: a non-empty --out that holds no run is refused, its files untouched",
       [](const fs::path& t) { building(t / "b", ply(200)); fs::create_directories(t / "r"); test::write_bytes(t / "r" / "notes.txt", "mine"); },
       "run '{}/b' --out '{}/r'", 2, "the output folder is not empty (it holds notes.txt)",
       [](const fs::path& t) {
         EXPECT_EQ(read_file(t / "r" / "notes.txt"), "mine");
         EXPECT_FALSE(fs::exists(t / "r" / "ledger.sqlite"));
         EXPECT_FALSE(fs::exists(t / "r" / "b"));
       }},
      {"run: --force writes into a non-empty --out",
       [](const fs::path& t) { building(t / "b", ply(200)); fs::create_directories(t / "r"); test::write_bytes(t / "r" / "notes.txt", "mine"); },
       "run '{}/b' --out '{}/r' --force", 0, "0 placed",
       [](const fs::path& t) {
         EXPECT_EQ(read_file(t / "r" / "notes.txt"), "mine");
         EXPECT_TRUE(fs::exists(t / "r" / "b" / "placements.json"));
       }},
      {"synth: a non-empty --out is refused, the survey there untouched",
       [](const fs::path& t) { fs::create_directories(t / "s"); test::write_bytes(t / "s" / "scan.ply", "my survey"); },
       "synth --roof-type SF --grade 1 --out '{}/s'", 2, "the output folder is not empty (it holds scan.ply)",
       [](const fs::path& t) {
         EXPECT_EQ(read_file(t / "s" / "scan.ply"), "my survey");
         EXPECT_FALSE(fs::exists(t / "s" / "building.toml"));
       }},
      {"cloud info: an all-NaN file has no bounding box and exits 65",
       [](const fs::path& t) { test::write_bytes(t / "n.ply", ply(5, true)); }, "cloud info '{}/n.ply' --json", 65,
       "no usable point", nullptr},
  };
}

TEST(BadInput, EveryRowGetsItsExitCodeAndMessage) {
  for (const Row& r : rows()) {
    SCOPED_TRACE(r.name);
    const test::TempDir tmp;
    r.make(tmp.path());
    const std::string t = tmp.path().string();
    const auto res = test::run_cli(fmt::format(fmt::runtime(r.args), t, t, t));
    EXPECT_EQ(res.exit_code, r.exit_code) << res.out << res.err;
    EXPECT_NE((res.err + res.out).find(r.phrase), std::string::npos) << "stderr: " << res.err << "\nstdout: " << res.out;
    if (r.check) r.check(tmp.path());
  }
}

TEST(BadInput, CloudInfoOfAnAllNanFileSaysNoBoundingBox) {
  const test::TempDir tmp;
  test::write_bytes(tmp / "n.ply", ply(5, true));
  const auto res = test::run_cli("cloud info '" + (tmp / "n.ply").string() + "' --json");
  EXPECT_EQ(res.exit_code, 65);
  const auto j = nlohmann::json::parse(res.out);
  EXPECT_TRUE(j["bbox"].is_null()) << res.out;
  EXPECT_EQ(j["points"], 0);
  EXPECT_EQ(j["dropped_nonfinite"], 5);
}

// A disk that fills in the middle of a streamed file (the survey cloud): "disk full", exit 75
// (worth retrying), and nothing of the file or its temp left.
TEST(BadInput, ADiskThatFillsMidFileSaysDiskFullAndLeavesNothing) {
  const test::TempDir tmp;
  ::setenv("JISHOU_TEST_DISK_BYTES", "100000", 1);  // the cloud alone is megabytes
  const auto res = test::run_cli("synth --roof-type SF --grade 1 --out '" + (tmp / "s").string() + "'");
  ::unsetenv("JISHOU_TEST_DISK_BYTES");
  EXPECT_EQ(res.exit_code, 75) << res.err;
  EXPECT_NE(res.err.find("scan.ply: write failed: disk full"), std::string::npos) << res.err;
  EXPECT_TRUE(fs::is_empty(tmp / "s"));
}

}  // namespace
