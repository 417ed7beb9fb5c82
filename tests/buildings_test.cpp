// Whole buildings: synth → run → outputs against truth; the ledger; resume after kills at several
// points; cancellation; determinism across thread counts; the GLB read back with tinygltf; inputs.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <tiny_gltf.h>
#include <unistd.h>

#include <OpenImageIO/imageio.h>
#include <fmt/format.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fcntl.h>
#include <map>
#include <set>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>

#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "library/catalogue.hpp"
#include "synth/starter_library.hpp"
#include "detection/crop.hpp"
#include "scheduler/building_input.hpp"
#include "scheduler/cloud_detections.hpp"
#include "scheduler/ledger.hpp"
#include "scheduler/run_lock.hpp"
#include "scheduler/template_store.hpp"
#include "tests/test_support.hpp"

extern char** environ;

namespace jishou {
namespace {
namespace fs = std::filesystem;
using test::run_cli;
using test::TempDir;

// One small synthetic building (flush gable roof, grade 1, no tile ends: 14 components and one
// false detection), its uninterrupted reference run, shared by the tests below.
class Buildings : public ::testing::Test {
 protected:
  // Made once for all of this file's test processes (test::shared_fixture); the tests only read it.
  static void SetUpTestSuite() {
    const auto f = test::shared_fixture("buildings", [](const fs::path& d) -> std::string {
      const std::string e = test::run_cli_step("synth --roof-type SF --grade 1 --seed 11 --no-tile-ends --false-positives 1 --id hall "
                                               "--out '" + (d / "hall").string() + "'");
      if (!e.empty()) return e;
      return test::run_cli_step("run '" + (d / "hall").string() + "' --out '" + (d / "ref").string() + "' --threads 2 --json",
                                d / "summary.json");
    });
    ASSERT_EQ(f.error, "");
    dir_ = f.dir;
    summary_ = nlohmann::json::parse(read_file(dir_ / "summary.json"));
  }
  static fs::path building() { return dir_ / "hall"; }
  static fs::path reference() { return dir_ / "ref"; }
  static std::string out_file(const fs::path& out, const std::string& name) { return read_file(out / "hall" / name); }
  // The deterministic outputs of a run folder equal the reference's, byte for byte.
  static void expect_same_outputs(const fs::path& out) {
    for (const char* f : {"placements.json", "roof.glb", "preview.png", "roof.ifc", "roof.city.json", "placements.csv", "report.html",
                          "viewer.html"})
      EXPECT_TRUE(out_file(out, f) == out_file(reference(), f)) << f << " differs from the uninterrupted run";
  }
  static fs::path dir_;
  static nlohmann::json summary_;
};
fs::path Buildings::dir_;
nlohmann::json Buildings::summary_;

TEST_F(Buildings, EndToEndAgainstTruth) {
  const auto truth = nlohmann::json::parse(read_file(building() / "truth.json"));
  const auto det = nlohmann::json::parse(read_file(building() / "detections.json"));
  // SF grade 1: 2 wen shou + 4 gable ridges × (immortal + 1 beast + chui shou).
  ASSERT_EQ(truth["components"].size(), 14u);
  const auto p = nlohmann::json::parse(out_file(reference(), "placements.json"));
  ASSERT_EQ(p["components"].size(), det["detections"].size());  // every detection has a row
  int placed = 0;
  for (std::size_t i = 0; i < p["components"].size(); ++i) {
    const auto& c = p["components"][i];
    EXPECT_EQ(c["index"], int(i));
    EXPECT_EQ(c["detection"], det["detections"][i]["id"]);
    const std::string st = c["status"];
    EXPECT_TRUE(st == "placed" || st == "rejected" || st == "skipped") << st;
    EXPECT_FALSE(c["reason"].get<std::string>().empty());
    if (st == "placed") {
      ++placed;
      EXPECT_LE(c["rms_m"].get<double>(), 0.02);  // accepted at the LoD 300 tolerance
      EXPECT_GE(c["lod"].get<int>(), 300);
      // T in full survey coordinates: the offset (+500000, +4400000, +50) is in it.
      EXPECT_NEAR(c["T"][0][3].get<double>(), 500000, 100);
      EXPECT_NEAR(c["T"][1][3].get<double>(), 4400000, 100);
    } else {
      EXPECT_EQ(c["lod"], 0);
    }
  }
  const auto& a = p["accuracy"];
  EXPECT_EQ(a["truth_components"], 14);
  // Measured 8 of 14 within 2 cm on this building with the engine of this commit (the zou shou
  // fit ~4 cm high at ~0.85 scale; see the report). The bound leaves one component of slack and
  // still fails when the chain breaks; wen shou and chui shou are placed within 1 cm.
  EXPECT_GE(a["placed_within_lod300"].get<int>(), 7) << a.dump();
  EXPECT_EQ(a["false_placements"], 0) << "something placed where no component is";
  EXPECT_EQ(summary_["accuracy"]["placed_within_lod300"], a["placed_within_lod300"]);
  EXPECT_EQ(summary_["placed"], placed);
  EXPECT_EQ(summary_["status"], "finished");
  // Ridge check: four gable ridges, each immortal + dragon; count rule against grade 1.
  const auto& rc = p["ridge_check"];
  EXPECT_EQ(rc["grade"], 1);
  for (const auto& r : rc["ridges"]) {
    EXPECT_LE(r["beasts"].size(), 2u);
  }
}

TEST_F(Buildings, LedgerContents) {
  Ledger ledger(reference(), false);
  const auto runs = ledger.runs();
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0].status, RunStatus::finished);
  EXPECT_EQ(runs[0].threads, 2);
  EXPECT_GT(runs[0].finished, runs[0].started);
  EXPECT_EQ(runs[0].config_hash.size(), 64u);
  const auto b = ledger.building("hall");
  ASSERT_TRUE(b);
  EXPECT_EQ(b->status, BuildingStatus::done);
  EXPECT_EQ(b->input_hash.size(), 64u);
  EXPECT_EQ(b->config_hash, runs[0].config_hash);
  const auto comps = ledger.components("hall");
  const auto p = nlohmann::json::parse(out_file(reference(), "placements.json"));
  ASSERT_EQ(comps.size(), p["components"].size());
  EXPECT_EQ(b->components, int(comps.size()));
  EXPECT_EQ(b->placed + b->rejected + b->skipped, int(comps.size()));
  for (const auto& c : comps) {
    EXPECT_EQ(c.run_id, runs[0].id);
    EXPECT_EQ(nlohmann::json::parse(c.result)["status"], c.status);
    EXPECT_EQ(p["components"][std::size_t(c.index)]["status"], c.status);
    EXPECT_GE(c.seconds, 0.0);
  }
  // SQLite in WAL mode.
  EXPECT_TRUE(fs::exists(reference() / "ledger.sqlite"));
  const auto st = run_cli("status '" + reference().string() + "' --json");
  ASSERT_EQ(st.exit_code, 0) << st.err;
  const auto sj = nlohmann::json::parse(st.out);
  EXPECT_EQ(sj["summary"]["buildings_done"], 1);
  EXPECT_EQ(sj["summary"]["components_finished"], int(comps.size()));
}

TEST_F(Buildings, GlbReadBackWithTinygltf) {
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  const std::string bytes = out_file(reference(), "roof.glb");
  ASSERT_TRUE(loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                          unsigned(bytes.size())))
      << err;
  const auto p = nlohmann::json::parse(out_file(reference(), "placements.json"));
  // Each (code, status) template once; the root turns z up into y up, its extras hold the offset;
  // under it the "components" group holds every placed or rejected fit with a pose.
  std::set<std::pair<std::string, std::string>> meshes;
  std::vector<nlohmann::json> fitted;
  for (const auto& c : p["components"])
    if (c["status"] != "skipped" && !c["T"].is_null()) {
      meshes.insert({c["code"].get<std::string>(), c["status"].get<std::string>()});
      fitted.push_back(c);
    }
  ASSERT_EQ(model.meshes.size(), meshes.size());
  const auto& root = model.nodes[0];
  ASSERT_EQ(root.rotation.size(), 4u);
  EXPECT_NEAR(root.rotation[0], -std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(root.rotation[3], std::sqrt(0.5), 1e-12);
  ASSERT_TRUE(root.extras.Has("survey_offset"));
  const auto& off = root.extras.Get("survey_offset");
  for (int k = 0; k < 3; ++k) EXPECT_EQ(off.Get(k).GetNumberAsDouble(), p["survey_offset"][std::size_t(k)].get<double>());
  const auto& group = model.nodes[std::size_t(root.children.at(0))];
  ASSERT_EQ(group.name, "components");
  ASSERT_EQ(group.children.size(), fitted.size());
  // Each node's matrix + the offset gives back placements.json's T (float JSON → 1e-6 m).
  for (std::size_t i = 0; i < fitted.size(); ++i) {
    const auto& c = fitted[i];
    const auto& n = model.nodes[std::size_t(group.children[i])];
    ASSERT_EQ(n.matrix.size(), 16u);
    EXPECT_EQ(n.extras.Get("detection").Get<std::string>(), c["detection"].get<std::string>());
    EXPECT_EQ(n.extras.Get("status").Get<std::string>(), c["status"].get<std::string>());
    const std::string mesh_name = model.meshes[std::size_t(n.mesh)].name;
    EXPECT_EQ(mesh_name, c["status"] == "placed" ? c["code"].get<std::string>() : c["code"].get<std::string>() + " (rejected)");
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(n.matrix[std::size_t(4 * k + r)], c["T"][r][k].get<double>(), 1e-12);
      EXPECT_NEAR(n.matrix[std::size_t(12 + r)] + off.Get(r).GetNumberAsDouble(), c["T"][r][3].get<double>(), 1e-6);
    }
  }
  for (const auto& m : model.meshes) {
    const auto& prim = m.primitives.at(0);
    const auto& pos = model.accessors[std::size_t(prim.attributes.at("POSITION"))];
    EXPECT_GT(pos.count, 10u);
    EXPECT_EQ(model.accessors[std::size_t(prim.indices)].count % 3, 0u);
  }
}

TEST_F(Buildings, PreviewIsAPng) {
  auto in = OIIO::ImageInput::open((reference() / "hall" / "preview.png").string());
  ASSERT_TRUE(in);
  EXPECT_EQ(in->spec().width, 960);
  EXPECT_EQ(in->spec().height, 720);
  EXPECT_EQ(in->spec().nchannels, 3);
  std::vector<unsigned char> px(960 * 720 * 3);
  ASSERT_TRUE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, px.data()));
  std::size_t green = 0, grey = 0;
  for (std::size_t i = 0; i < px.size(); i += 3) {
    if (px[i + 1] > px[i] + 40 && px[i + 1] > px[i + 2] + 40) ++green;  // placed templates
    if (px[i] == px[i + 1] && px[i] == px[i + 2] && px[i] < 250) ++grey;  // scan points
  }
  EXPECT_GT(green, 200u);
  EXPECT_GT(grey, 10000u);
}

TEST_F(Buildings, DeterministicAcrossThreadCounts) {
  TempDir out;
  const auto r = run_cli("run '" + building().string() + "' --out '" + (out / "t1").string() + "' --threads 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_same_outputs(out / "t1");
}

// A template cache far under one model (every model dropped as soon as another is built, and
// rebuilt when needed again) places exactly what the unbounded one does: a model depends only on
// its code, density bucket and the run's seed.
TEST_F(Buildings, ATinyTemplateCacheGivesTheSameOutputs) {
  TempDir out;
  const auto r = run_cli("run '" + building().string() + "' --out '" + (out / "c").string() + "' --threads 2 --json --template-cache-mb 0.001");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto s = nlohmann::json::parse(r.out);
  EXPECT_GT(s["template_models_evicted"].get<int>(), 0);
  EXPECT_GT(s["template_models"].get<int>(), summary_["template_models"].get<int>());  // rebuilds counted
  expect_same_outputs(out / "c");
}

TEST(TemplateStore, DropsTheLeastRecentlyUsedAndRebuildsItIdentically) {
  const Library& lib = test::starter();
  ASSERT_GE(lib.entries.size(), 3u);
  const std::string a = lib.entries[0].code, b = lib.entries[1].code, c = lib.entries[2].code;
  const int bucket = density_bucket(0.01, lib.entries[0].nominal_size_m);
  TemplateStore probe(lib);
  const std::size_t ba = probe.model(a, bucket, 7)->memory_bytes(), bb = probe.model(b, bucket, 7)->memory_bytes(),
                    bc = probe.model(c, bucket, 7)->memory_bytes();
  ASSERT_GT(std::min({ba, bb, bc}), 1000u);
  // Room for a with b or with c, not all three: a, b, a again, then c drops b (least recently used), not a.
  const std::size_t budget = std::max(ba + bb, ba + bc);
  TemplateStore store(lib, nullptr, budget);
  const auto a1 = store.model(a, bucket, 7);
  (void)store.model(b, bucket, 7);
  (void)store.model(a, bucket, 7);
  (void)store.model(c, bucket, 7);
  TemplateStore::Stats st = store.stats();
  EXPECT_EQ(st.built, 3u);
  EXPECT_EQ(st.evicted, 1u);
  EXPECT_EQ(st.held_bytes, ba + bc);
  EXPECT_EQ(st.peak_bytes, ba + bb + bc);
  EXPECT_EQ(store.model(a, bucket, 7), a1) << "the most recently used model was dropped";
  EXPECT_EQ(store.stats().built, 3u);
  // A model far over the budget is still served, and the rest dropped for it; rebuilt, it is the same.
  TemplateStore tiny(lib, nullptr, 1);
  const auto t1 = tiny.model(a, bucket, 7);
  (void)tiny.model(b, bucket, 7);
  const auto t2 = tiny.model(a, bucket, 7);
  st = tiny.stats();
  EXPECT_EQ(st.built, 3u);
  EXPECT_EQ(st.evicted, 2u);
  ASSERT_NE(t1, t2);
  ASSERT_EQ(t1->dense.size(), t2->dense.size());
  EXPECT_TRUE(std::equal(t1->dense.begin(), t1->dense.end(), t2->dense.begin()));
  ASSERT_EQ(t1->features.size(), t2->features.size());
  for (std::size_t i = 0; i < t1->features.size(); ++i) ASSERT_EQ(t1->features[i], t2->features[i]) << "feature " << i;
}

TEST_F(Buildings, ResumeAfterKillsAtSeveralPoints) {
  for (const char* point : {"component:1", "component:7", "outputs:1"}) {
    SCOPED_TRACE(point);
    TempDir out;
    ::setenv("JISHOU_TEST_CRASH", point, 1);
    const auto killed = run_cli("run '" + building().string() + "' --out '" + (out / "o").string() + "' --threads 2");
    ::unsetenv("JISHOU_TEST_CRASH");
    ASSERT_EQ(killed.exit_code, 137) << killed.err;
    {
      Ledger l(out / "o", false);
      EXPECT_EQ(l.runs().back().status, RunStatus::running);  // died without closing its run
      EXPECT_EQ(l.building("hall")->status, BuildingStatus::pending);
    }
    const auto again = run_cli("run '" + building().string() + "' --out '" + (out / "o").string() + "'");
    EXPECT_EQ(again.exit_code, 2) << "an existing ledger needs --resume";
    const auto resumed = run_cli("run '" + building().string() + "' --out '" + (out / "o").string() + "' --resume --json");
    ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
    const auto s = nlohmann::json::parse(resumed.out);
    const int total = summary_["components"];
    const int expected_redo = std::string(point) == "component:1" ? total - 1 : std::string(point) == "component:7" ? total - 7 : 0;
    EXPECT_EQ(s["components_computed"], expected_redo);  // only what was not finished
    expect_same_outputs(out / "o");
    Ledger l(out / "o", false);
    EXPECT_EQ(l.building("hall")->status, BuildingStatus::done);
    EXPECT_EQ(l.runs().back().status, RunStatus::finished);
    // A second resume has nothing left to do.
    const auto third = run_cli("run '" + building().string() + "' --out '" + (out / "o").string() + "' --resume --json");
    ASSERT_EQ(third.exit_code, 0);
    EXPECT_EQ(nlohmann::json::parse(third.out)["buildings_run"], 0);
  }
}

// Starts the CLI in the background; returns its pid.
pid_t spawn_cli(const std::vector<std::string>& args) {
  std::vector<std::string> all = {jishou::test::cli_path()};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  EXPECT_EQ(posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}

// Waits until the run's ledger holds at least `rows` component rows (or 60 s).
void wait_for_rows(const fs::path& out, std::size_t rows) {
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    try {
      if (Ledger::exists(out) && Ledger(out, false).components("hall").size() >= rows) return;
    } catch (const Error&) {
    }
  }
}

TEST_F(Buildings, SigkillAndSigintMidRunThenResume) {
  for (int sig : {SIGKILL, SIGINT}) {
    SCOPED_TRACE(sig);
    TempDir out;
    const fs::path o = out / "o";
    const pid_t pid = spawn_cli({"run", building().string(), "--out", o.string(), "--threads", "2"});
    wait_for_rows(o, 3);
    ASSERT_EQ(::kill(pid, sig), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    if (sig == SIGKILL) {
      EXPECT_TRUE(WIFSIGNALED(status));
      // No live process holds the run's lock: status says the run was interrupted, not running.
      const auto st = run_cli("status '" + o.string() + "' --json");
      const auto sj = nlohmann::json::parse(st.out);
      EXPECT_EQ(sj["runs"].back()["status"], "interrupted") << st.out;
      EXPECT_FALSE(sj.contains("live_pid"));
    } else {
      // Clean cancellation: exit 130, the run marked cancelled, every row whole.
      ASSERT_TRUE(WIFEXITED(status));
      EXPECT_EQ(WEXITSTATUS(status), 130);
      Ledger l(o, false);
      EXPECT_EQ(l.runs().back().status, RunStatus::cancelled);
      for (const auto& c : l.components("hall")) EXPECT_EQ(nlohmann::json::parse(c.result)["status"], c.status);
    }
    const auto resumed = run_cli("run '" + building().string() + "' --out '" + o.string() + "' --resume");
    ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
    expect_same_outputs(o);
  }
}

// While a run holds an output folder's lock (here this test process), another run there is
// refused naming the holder's pid, and `status` names the live run; once it is let go, both work.
TEST_F(Buildings, ARunOnAFolderAnotherRunHoldsIsRefused) {
  TempDir out;
  const fs::path o = out / "o";
  ASSERT_EQ(run_cli("run '" + building().string() + "' --out '" + o.string() + "'").exit_code, 0);
  {
    const RunLock held(o);
    const auto second = run_cli("run '" + building().string() + "' --out '" + o.string() + "' --resume");
    EXPECT_EQ(second.exit_code, 75) << second.err;
    EXPECT_NE(second.err.find(fmt::format("another jishou run (pid {})", ::getpid())), std::string::npos) << second.err;
    const auto fresh = run_cli("run '" + building().string() + "' --out '" + (out / "p").string() + "'");
    EXPECT_EQ(fresh.exit_code, 0) << "another folder is free";
    const auto sj = nlohmann::json::parse(run_cli("status '" + o.string() + "' --json").out);
    EXPECT_EQ(sj["live_pid"], ::getpid());
    EXPECT_EQ(RunLock::holder(o), std::optional<long>(::getpid()));
  }
  EXPECT_EQ(RunLock::holder(o), std::nullopt);
  const auto sj = nlohmann::json::parse(run_cli("status '" + o.string() + "' --json").out);
  EXPECT_FALSE(sj.contains("live_pid"));
  EXPECT_EQ(sj["runs"].size(), 1u);  // the refused run left no row
  EXPECT_EQ(sj["runs"][0]["status"], "finished");
  EXPECT_EQ(run_cli("run '" + building().string() + "' --out '" + o.string() + "' --resume").exit_code, 0);
  expect_same_outputs(o);
}

// A disk that fills during the outputs: the run says "disk full" and exits 75 (worth retrying),
// leaves no temp file and no half-written output, and --resume once there is room again ends
// with the outputs of an uninterrupted run.
TEST_F(Buildings, DiskFullThenResumeGivesTheSameOutputs) {
  TempDir out;
  const fs::path o = out / "o";
  ::setenv("JISHOU_TEST_DISK_BYTES", "200000", 1);  // less than the building's deliverables
  const auto full = run_cli("run '" + building().string() + "' --out '" + o.string() + "' --threads 2");
  ::unsetenv("JISHOU_TEST_DISK_BYTES");
  EXPECT_EQ(full.exit_code, 75) << full.err;
  EXPECT_NE(full.err.find("disk full"), std::string::npos) << full.err;
  for (const auto& e : fs::recursive_directory_iterator(o))
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  EXPECT_FALSE(fs::exists(o / "hall" / "placements.json"));
  {
    Ledger l(o, false);
    EXPECT_EQ(l.building("hall")->status, BuildingStatus::pending);
    EXPECT_EQ(l.runs().back().status, RunStatus::failed);
  }
  const auto resumed = run_cli("run '" + building().string() + "' --out '" + o.string() + "' --resume --json");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(nlohmann::json::parse(resumed.out)["components_computed"], 0);  // every row was kept
  expect_same_outputs(o);
}

TEST_F(Buildings, ChangedInputIsRedone) {
  TempDir t;
  fs::copy(building(), t / "hall", fs::copy_options::recursive);
  const auto r1 = run_cli("run '" + (t / "hall").string() + "' --out '" + (t / "o").string() + "' --no-preview --json");
  ASSERT_EQ(r1.exit_code, 0) << r1.err;
  // Edit the detections (drop the last one): the building's input hash changes, it is redone.
  auto det = nlohmann::json::parse(read_file(t / "hall" / "detections.json"));
  det["detections"].erase(det["detections"].size() - 1);
  write_text_atomic(t / "hall" / "detections.json", det.dump());
  const auto r2 = run_cli("run '" + (t / "hall").string() + "' --out '" + (t / "o").string() + "' --no-preview --resume --json");
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  const auto s = nlohmann::json::parse(r2.out);
  EXPECT_EQ(s["buildings_run"], 1);
  EXPECT_EQ(s["components"], int(det["detections"].size()));
  EXPECT_EQ(s["components_computed"], int(det["detections"].size()));
}

// ---- inputs ------------------------------------------------------------------------------------

void write(const fs::path& p, const std::string& s) { test::write_bytes(p, s); }

template <typename E, typename F>
void expect_error(F f, const std::string& needle1, const std::string& needle2 = "") {
  try {
    f();
    ADD_FAILURE() << "no exception";
  } catch (const E& e) {
    EXPECT_NE(std::string(e.what()).find(needle1), std::string::npos) << e.what();
    if (!needle2.empty()) {
      EXPECT_NE(std::string(e.what()).find(needle2), std::string::npos) << e.what();
    }
  }
}

// Twenty kills spread over a three-building run, each resumed in the same folder: after a
// component row is committed, inside a many-file write (temps written and flushed, none renamed),
// after a building's files before the ledger marks it done. The outputs and the ledger's rows
// equal an uninterrupted run's byte for byte, no temp file is left, every kill after a component
// keeps its rows, and the last resume computes only what no earlier process committed.
TEST(FaultInjection, TwentyKillsAcrossAThreeBuildingRunLeaveTheSameOutputs) {
  TempDir dir;
  const fs::path site = dir / "site", ref = dir / "ref", o = dir / "o";
  // The sparsest survey synth makes (10 cm): the test is of the kills, not the fits, and 22 runs
  // of it take 4 minutes under the sanitizers.
  ASSERT_EQ(run_cli("synth --complex 3 --seed 4 --spacing 0.1 --out '" + site.string() + "'").exit_code, 0);
  const std::string manifest = (site / "complex.toml").string();
  ASSERT_EQ(run_cli("run '" + manifest + "' --out '" + ref.string() + "' --threads 2").exit_code, 0);
  const auto rows = [](const fs::path& out) {
    std::size_t n = 0;
    if (!Ledger::exists(out)) return n;
    const Ledger l(out, false);
    for (const auto& b : l.buildings()) n += l.components(b.id).size();
    return n;
  };
  // Mostly right after a component (one row a process); every seventh kill inside the next
  // building's write or after it, which lets that process finish the building's components
  // (about 90, 50 and 20 here).
  const std::vector<std::string> points = {"component:1", "component:1", "component:1", "component:1", "component:1",
                                           "component:1", "write:1",     "component:1", "component:1", "component:1",
                                           "component:1", "component:1", "component:1", "outputs:1"};
  int kills = 0;
  for (int k = 0; k < 20; ++k) {
    const std::string point = points[std::size_t(k) % points.size()];
    SCOPED_TRACE(point);
    const std::size_t before = rows(o);
    ::setenv("JISHOU_TEST_CRASH", point.c_str(), 1);
    // One building at a time, so that a kill inside a building's write comes once per building.
    const auto r = run_cli("run '" + manifest + "' --out '" + o.string() + "' --threads 2 --buildings-in-flight 1 --resume");
    ::unsetenv("JISHOU_TEST_CRASH");
    if (r.exit_code == 0) break;  // finished before the point came
    ASSERT_EQ(r.exit_code, 137) << r.err;
    ++kills;
    if (point == "component:1") {
      EXPECT_EQ(rows(o), before + 1) << "a committed row was lost";
    }
  }
  EXPECT_EQ(kills, 20) << "the run should outlast the kills";
  const std::size_t committed = rows(o);
  const auto last = run_cli("run '" + manifest + "' --out '" + o.string() + "' --threads 2 --resume --json");
  ASSERT_EQ(last.exit_code, 0) << last.err;
  const auto s = nlohmann::json::parse(last.out);
  EXPECT_EQ(s["components_computed"].get<std::size_t>(), s["components"].get<std::size_t>() - committed);
  const Ledger a(ref, false), b(o, false);
  for (const auto& lb : a.buildings()) {
    SCOPED_TRACE(lb.id);
    for (const char* f : {"placements.json", "roof.glb", "preview.png", "roof.ifc", "roof.city.json", "placements.csv",
                          "report.html", "viewer.html"})
      EXPECT_TRUE(read_file(ref / lb.id / f) == read_file(o / lb.id / f)) << f << " differs from the uninterrupted run";
    const auto ra = a.components(lb.id), rb = b.components(lb.id);
    ASSERT_EQ(ra.size(), rb.size());
    for (std::size_t i = 0; i < ra.size(); ++i) EXPECT_EQ(ra[i].result, rb[i].result) << "row " << i;
    EXPECT_EQ(b.building(lb.id)->summary, lb.summary);
  }
  for (const auto& e : fs::recursive_directory_iterator(o))
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << "left behind: " << e.path();
}

TEST(BuildingInputs, BuildingTomlErrorsNameTheKeyOrFile) {
  TempDir t;
  const fs::path b = t / "b";
  fs::create_directories(b);
  write(b / "scan.xyz", "0 0 0\n1 1 1\n");
  const std::string ok = "name = \"x\"\nroof_type = \"SH\"\ngrade = 3\ncloud = \"scan.xyz\"\n";
  write(b / "building.toml", ok);
  const BuildingInput in = load_building(b);
  EXPECT_EQ(in.id, "b");
  EXPECT_EQ(in.grade, 3);
  EXPECT_FALSE(in.detections);
  write(b / "building.toml", ok + "colour = \"red\"\n");
  expect_error<DataError>([&] { load_building(b); }, "building.toml", "unknown key 'colour'");
  write(b / "building.toml", "name = \"x\"\nroof_type = \"XX\"\ngrade = 3\ncloud = \"scan.xyz\"\n");
  expect_error<DataError>([&] { load_building(b); }, "building.toml", "roof_type");
  write(b / "building.toml", "name = \"x\"\nroof_type = \"SH\"\ngrade = \"3\"\ncloud = \"scan.xyz\"\n");
  expect_error<DataError>([&] { load_building(b); }, "building.toml", "grade");
  write(b / "building.toml", "name = \"x\"\nroof_type = \"SH\"\ngrade = 3\n");
  expect_error<DataError>([&] { load_building(b); }, "building.toml", "missing key 'cloud'");
  write(b / "building.toml", ok + "detections = \"nope.json\"\n");
  expect_error<MissingInput>([&] { load_building(b); }, "nope.json");
  write(b / "building.toml", "name = \"x\"\nroof_type = \"SH\"\ngrade = 3\ncloud = \"scan.xyz\"\n[[oops\n");
  expect_error<DataError>([&] { load_building(b); }, "building.toml", "line");
  expect_error<MissingInput>([&] { load_building(t / "absent"); }, "absent");
}

TEST(BuildingInputs, DetectionErrorsNameTheEntry) {
  TempDir t;
  const fs::path f = t / "d.json";
  write(f, R"({"detections":[{"code":"DGRDEZS01","confidence":0.9,"box":{"min":[0,0,0],"max":[1,1,1]},"facing":[3,4,7]},
               {"class":"long","confidence":0.4,"sphere":{"centre":[1,2,3],"radius":0.3},
                "alternatives":[{"class":"feng","confidence":0.3}]}]})");
  const auto d = read_detections(f);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].id, "d0");
  ASSERT_TRUE(d[0].facing.has_value());  // made horizontal and unit
  EXPECT_NEAR(d[0].facing->x(), 0.6, 1e-12);
  EXPECT_NEAR(d[0].facing->y(), 0.8, 1e-12);
  EXPECT_EQ(d[0].facing->z(), 0.0);
  EXPECT_FALSE(d[1].facing.has_value());
  EXPECT_FALSE(d[0].region.floor_z.has_value());
  EXPECT_EQ(d[1].label, "long");
  EXPECT_FALSE(d[1].region.is_box);
  EXPECT_EQ(d[1].alternatives.size(), 1u);
  const auto [lo, hi] = d[1].region.bounds(0.1);
  EXPECT_DOUBLE_EQ(hi.x() - lo.x(), 0.8);
  struct Bad {
    const char* json;
    const char* needle;
  };
  const Bad bad[] = {
      {R"({"detections":[{"code":"DGRDEZS01","confidence":0.9,"image_box":[1,2,3,4]}]})", "image boxes"},
      {R"({"detections":[{"code":"DGRDEZS01","confidence":1.5,"box":{"min":[0,0,0],"max":[1,1,1]}}]})", "confidence"},
      {R"({"detections":[{"code":"XXRDEZS01","confidence":0.5,"box":{"min":[0,0,0],"max":[1,1,1]}}]})", "detection 0"},
      {R"({"detections":[{"class":"unicorn","confidence":0.5,"box":{"min":[0,0,0],"max":[1,1,1]}}]})", "unicorn"},
      {R"({"detections":[{"code":"DGRDEZS01","confidence":0.5,"box":{"min":[0,0,0],"max":[1,1]}}]})", "box max"},
      {R"({"detections":[{"code":"DGRDEZS01","confidence":0.5,"box":{"min":[2,0,0],"max":[1,1,1]}}]})", "min exceeds"},
      {R"({"detections":[{"code":"DGRDEZS01","confidence":0.5}]})", "region"},
      {R"({"detections":[{"code":"DGRDEZS01","confidence":0.5,"sphere":{"centre":[0,0,0],"radius":-1}}]})", "radius"},
      {R"({"detections":[{"code":"DGRDEZS01","confidence":0.5,"box":{"min":[0,0,0],"max":[1,1,1]},"colour":1}]})", "colour"},
      {R"({"detections":[{"code":"DGRDEZS01","confidence":0.5,"box":{"min":[0,0,0],"max":[1,1,1]},"facing":[0,0,1]}]})", "horizontal"},
      {R"({"detections":[{"code":"DGRDEZS01","confidence":0.5,"box":{"min":[0,0,0],"max":[1,1,1]},"facing":[1,0]}]})", "facing"},
      {R"({"detections":[{"code":"DGRDEZS01","confidence":0.5,"box":{"min":[0,0,0],"max":[1,1,1]},"floor_z":"low"}]})", "floor_z"},
      {R"({"detections":[{"code":"DGRDEZS01","confidence":0.5,"box":{"min":[0,0,0],"max":[1,1,1]},"floor_z":1}]})", "below the region's top"},
      {R"({"detections":[)", "not valid JSON"},
      {R"({"boxes":[]})", "detections"},
  };
  for (const auto& b : bad) {
    write(f, b.json);
    expect_error<DataError>([&] { read_detections(f); }, "d.json", b.needle);
  }
}

// A region's floor (the ridge top a component stands on) keeps the points under it out of the
// crop, at survey coordinates, and survives the cloud detections' JSON to the reader unchanged.
TEST(BuildingInputs, AFloorKeepsThePointsUnderItOutOfTheCropAndRoundTrips) {
  Cloud c;
  c.origin = Eigen::Vector3d(500000.0, 4400000.0, 50.0);
  for (int i = 0; i <= 40; ++i) c.points.emplace_back(0.1f, 0.1f, float(0.01 * i));  // z 50.00 … 50.40
  Region r;
  r.lo = c.origin + Eigen::Vector3d(0, 0, 0.2);
  r.hi = c.origin + Eigen::Vector3d(0.2, 0.2, 0.3);
  const CropSettings cs{0.0, 0.1};  // grown 0.1 m: z 50.10 … 50.40 without a floor
  EXPECT_EQ(crop_region(c, r, cs).size(), 31u);
  r.floor_z = 50.155;  // the points at 50.16 … 50.40 stay
  const Cloud crop = crop_region(c, r, cs);
  ASSERT_EQ(crop.size(), 25u);
  for (const auto& p : crop.points) EXPECT_GE(double(p.z()) + crop.origin.z(), *r.floor_z);
  Detection d;
  d.id = "c000";
  d.label = "long";
  d.confidence = 0.8;
  d.region = r;
  TempDir t;
  write(t / "d.json", cloud_detections_json({d}).dump());
  const auto back = read_detections(t / "d.json");
  ASSERT_EQ(back.size(), 1u);
  ASSERT_TRUE(back[0].region.floor_z.has_value());
  EXPECT_EQ(*back[0].region.floor_z, 50.155);  // JSON keeps a double's 17 digits
}

TEST(BuildingInputs, ComplexManifestPathsAndGlobs) {
  TempDir t;
  for (const char* n : {"a1", "a2", "b1"}) {
    fs::create_directories(t / n);
    write(t / n / "scan.xyz", "0 0 0\n");
    write(t / n / "building.toml", "name = \"x\"\nroof_type = \"SH\"\ngrade = 1\ncloud = \"scan.xyz\"\n");
  }
  write(t / "c.toml", "name = \"site\"\nbuildings = [\"b1\", \"a*\"]\n");
  const RunInputs in = resolve_run_inputs(t / "c.toml");
  ASSERT_EQ(in.buildings.size(), 3u);
  EXPECT_EQ(in.buildings[0].filename(), "b1");
  EXPECT_EQ(in.buildings[1].filename(), "a1");
  EXPECT_EQ(in.buildings[2].filename(), "a2");
  write(t / "c.toml", "name = \"site\"\nbuildings = [\"z*\"]\n");
  expect_error<DataError>([&] { resolve_run_inputs(t / "c.toml"); }, "c.toml", "z*");
  write(t / "c.toml", "name = \"site\"\nbuildings = [\"missing\"]\n");
  expect_error<MissingInput>([&] { resolve_run_inputs(t / "c.toml"); }, "missing");
  write(t / "c.toml", "name = \"site\"\nbuildings = [\"a1\", \"a1\"]\n");
  expect_error<DataError>([&] { resolve_run_inputs(t / "c.toml"); }, "c.toml", "a1");
  write(t / "c.toml", "name = \"site\"\nbuildings = [\"a1\"]\nextra = 1\n");
  expect_error<DataError>([&] { resolve_run_inputs(t / "c.toml"); }, "c.toml", "extra");
  EXPECT_EQ(resolve_run_inputs(t / "a1").buildings.size(), 1u);
}

TEST(BuildingInputs, BadCloudBecomesStatusRowsNotACrash) {
  TempDir t;
  const fs::path b = t / "bad";
  fs::create_directories(b);
  write(b / "scan.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty float x\nend_header\n");
  write(b / "building.toml", "name = \"x\"\nroof_type = \"SH\"\ngrade = 1\ncloud = \"scan.ply\"\ndetections = \"d.json\"\n");
  write(b / "d.json", R"({"detections":[{"code":"SHRDECS01","confidence":0.9,"box":{"min":[0,0,0],"max":[1,1,1]}}]})");
  const auto r = run_cli("run '" + b.string() + "' --out '" + (t / "o").string() + "' --json");
  ASSERT_EQ(r.exit_code, 65) << r.err;  // a failed building is not a success (its reason on stderr)
  EXPECT_NE(r.err.find("building bad failed"), std::string::npos) << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  ASSERT_EQ(summary["failed_buildings"].size(), 1u);
  EXPECT_EQ(summary["failed_buildings"][0]["exit_code"], 65);
  const auto p = nlohmann::json::parse(read_file(t / "o" / "bad" / "placements.json"));
  EXPECT_EQ(p["status"], "failed");
  EXPECT_NE(p["error"].get<std::string>().find("scan.ply"), std::string::npos);
  ASSERT_EQ(p["components"].size(), 1u);
  EXPECT_EQ(p["components"][0]["status"], "skipped");
  EXPECT_NE(p["components"][0]["reason"].get<std::string>().find("building not loaded"), std::string::npos);
}

TEST(RidgeRule, AZouShouTheDetectorMissedIsInferredAndPlaced) {
  // A perfectly detected SA hall (grade 3: immortal + 3 on each hip ridge); one middle beast's
  // detection removed. With the ridge rule it comes back as "ridge…" and is placed within LoD 300
  // where the truth has it; without, it is missed. The rule also gives the rows' members their
  // heading as a prior, which may settle another fit (never unsettle one): at least one more within.
  TempDir t;
  const fs::path b = t / "hall";
  // The dense survey: this tests the ridge rule, not what sparse data allows.
  const auto s = run_cli("synth --roof-type SA --grade 3 --seed 5 --survey close --no-tile-ends --false-positives 0 --perfect-detector --id hall --out '" +
                         b.string() + "' --json");
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const Library lib = starter_library();
  auto det = nlohmann::json::parse(read_file(b / "detections.json"));
  auto& list = det["detections"];
  std::string removed_code;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const Entry* e = lib.find(list[i]["code"].get<std::string>());
    ASSERT_NE(e, nullptr);
    if (e->category == Category::zou_shou && e->beast == ridge_row_order()[2].beast) {
      removed_code = e->code;
      list.erase(i);
      break;
    }
  }
  ASSERT_FALSE(removed_code.empty()) << "no row-position-2 beast detected";
  write_text_atomic(b / "detections.json", det.dump(1) + "\n");
  const auto with = run_cli("run '" + b.string() + "' --out '" + (t / "with").string() + "' --threads 2 --json");
  ASSERT_EQ(with.exit_code, 0) << with.err;
  const auto without = run_cli("run '" + b.string() + "' --out '" + (t / "without").string() + "' --threads 2 --json --no-ridge-infill");
  ASSERT_EQ(without.exit_code, 0) << without.err;
  const auto pw = nlohmann::json::parse(read_file(t / "with" / "hall" / "placements.json"));
  const auto po = nlohmann::json::parse(read_file(t / "without" / "hall" / "placements.json"));
  int inferred = 0;
  for (const auto& c : pw["components"]) {
    if (c["detection"].get<std::string>().rfind("ridge", 0) != 0) continue;
    ++inferred;
    EXPECT_TRUE(pw["accuracy"]["placed_errors_m"].contains(c["detection"].get<std::string>())) << pw["accuracy"].dump();
    EXPECT_EQ(c["status"], "placed") << c.dump();
    EXPECT_EQ(c["code"], removed_code);
    EXPECT_LT(c["confidence"].get<double>(), 0.5);
  }
  EXPECT_EQ(inferred, 1);
  EXPECT_EQ(pw["components"].size(), po["components"].size() + 1);
  EXPECT_GE(pw["accuracy"]["placed_within_lod300"].get<int>(), po["accuracy"]["placed_within_lod300"].get<int>() + 1)
      << pw["accuracy"].dump();
  EXPECT_EQ(pw["accuracy"]["false_placements"], 0);
}

TEST(Synth, PresetHas94ComponentsAndRules) {
  TempDir t;
  const auto r = run_cli("synth --preset taihemen --out '" + (t / "g").string() + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto truth = nlohmann::json::parse(read_file(t / "g" / "truth.json"));
  // Double eave: 8 beast ridges (4 per eave) × (immortal + 7 beasts + chui shou) + 4 gable-ridge
  // chui shou + 2 wen shou + 8 tao shou + 8 tile ends (4 lower eave sides, 4 upper) = 94.
  ASSERT_EQ(truth["components"].size(), 94u);
  std::map<std::string, int> by_class;
  for (const auto& c : truth["components"]) ++by_class[c["class"].get<std::string>()];
  EXPECT_EQ(by_class["wenshou"], 2);
  EXPECT_EQ(by_class["xianren"], 8);  // the immortal on each of the eight beast ridges, both eaves
  EXPECT_EQ(by_class["xiayu"], 8);    // the seventh beast, the last of a seven-beast row
  EXPECT_EQ(by_class["xiezhi"], 0);   // the eighth is not there
  EXPECT_EQ(by_class["chuishou"], 12);
  EXPECT_EQ(by_class["taoshou"], 8);  // both eaves
  const auto bt = load_building(t / "g");
  EXPECT_EQ(bt.roof_type, "DG");
  EXPECT_EQ(bt.grade, 7);
  EXPECT_EQ(run_cli("synth --roof-type SH --grade 4 --out '" + (t / "x").string() + "'").exit_code, 2);
}

}  // namespace
}  // namespace jishou
