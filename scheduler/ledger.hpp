// The run ledger: SQLite in WAL mode in the output folder (OUT/ledger.sqlite). Tables runs,
// buildings, components (and meta). Every write is one transaction, so a kill -9 at any point
// leaves the rows of finished work and nothing half-written. Not thread-safe: one owner thread.
#pragma once
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "detection/outcome.hpp"

struct sqlite3;

namespace jishou {

inline constexpr const char* kLedgerFile = "ledger.sqlite";

// A building in the ledger: planned and not finished, finished with its outputs, or failed (its
// inputs could not be loaded; the reason is in `error`).
enum class BuildingStatus { pending, done, failed };
const char* to_string(BuildingStatus s);
std::optional<BuildingStatus> parse_building_status(std::string_view text);
// A run in the ledger; `interrupted`: it was "running" when its process died (no live holder of
// the run lock, scheduler/run_lock.hpp).
enum class RunStatus { running, finished, cancelled, failed, interrupted };
const char* to_string(RunStatus s);
std::optional<RunStatus> parse_run_status(std::string_view text);
// In JSON a status is its word (never its number).
NLOHMANN_JSON_SERIALIZE_ENUM(BuildingStatus, {{BuildingStatus::pending, "pending"},
                                              {BuildingStatus::done, "done"},
                                              {BuildingStatus::failed, "failed"}})
NLOHMANN_JSON_SERIALIZE_ENUM(RunStatus, {{RunStatus::running, "running"},
                                         {RunStatus::finished, "finished"},
                                         {RunStatus::cancelled, "cancelled"},
                                         {RunStatus::failed, "failed"},
                                         {RunStatus::interrupted, "interrupted"}})

struct LedgerBuilding {
  std::string id;
  std::string dir;
  std::string input_hash, config_hash;
  BuildingStatus status = BuildingStatus::pending;
  int components = 0, placed = 0, rejected = 0, skipped = 0;
  double seconds = 0;
  std::string error;        // why a building failed to load
  std::string summary;      // JSON of the building's summary (counts, ridge check, accuracy)
};

struct LedgerComponent {
  std::string building;
  int index = 0;
  std::string detection, code;
  ComponentStatus status = ComponentStatus::skipped;
  std::string reason;
  std::string result;       // JSON row of placements.json
  double seconds = 0;
  long long run_id = 0;
};

struct LedgerRun {
  long long id = 0;
  double started = 0, finished = 0;  // Unix seconds
  RunStatus status = RunStatus::running;
  std::string command, config_hash;
  int threads = 0;
  bool resumed = false;
};

class Ledger {
 public:
  // Opens (creating when `create`) OUT/ledger.sqlite; MissingInput when it is absent and !create,
  // DataError when the file is not a jishou ledger, OutputError when it cannot be written,
  // TemporaryFailure for a full disk ("disk full") or another passing SQLite fault.
  Ledger(const std::filesystem::path& out_dir, bool create);
  ~Ledger();
  Ledger(const Ledger&) = delete;
  Ledger& operator=(const Ledger&) = delete;

  static bool exists(const std::filesystem::path& out_dir);

  long long begin_run(const std::string& command, const std::string& config_hash, int threads, bool resumed);
  // Inserts a run recorded elsewhere (a cluster task's file); `r.id` when non-zero, else a new id.
  long long add_run(const LedgerRun& r);
  void end_run(long long run_id, RunStatus status);
  // Runs still "running" become "interrupted" (call it holding the run lock); how many did.
  int mark_interrupted();

  std::optional<LedgerBuilding> building(const std::string& id) const;
  // Inserts or replaces a building as pending; when `keep_components` is false its component rows go.
  void plan_building(const LedgerBuilding& b, bool keep_components);
  void finish_building(const LedgerBuilding& b);

  std::vector<LedgerComponent> components(const std::string& building) const;
  void add_component(const LedgerComponent& c);

  std::vector<LedgerRun> runs() const;
  std::vector<LedgerBuilding> buildings() const;

 private:
  void exec(const char* sql) const;
  sqlite3* db_ = nullptr;
  std::filesystem::path file_;
};

}  // namespace jishou
