#include "scheduler/ledger.hpp"

#include <fmt/format.h>
#include <sqlite3.h>

#include <chrono>

#include "library/error.hpp"

namespace jishou {
namespace fs = std::filesystem;

namespace {

double now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// An SQLite failure on `file` as the error it is: a file that is no ledger (65), a full disk (75,
// "disk full"), a folder or file that cannot be written (73), anything else passing (75).
[[noreturn]] void throw_sqlite(const fs::path& file, const std::string& what, int rc, const std::string& msg) {
  const std::string text = fmt::format("{}: SQLite {} failed: {}", file.string(), what, msg);
  switch (rc & 0xff) {
    case SQLITE_NOTADB:
    case SQLITE_CORRUPT: throw DataError(file, "not a usable SQLite ledger: " + msg);
    case SQLITE_FULL: throw TemporaryFailure(text + " (disk full)");
    case SQLITE_CANTOPEN:
    case SQLITE_READONLY:
    case SQLITE_PERM:
    case SQLITE_AUTH: throw OutputError(file, fmt::format("SQLite {} failed: {}", what, msg));
    default: throw TemporaryFailure(text);
  }
}

// A prepared statement with positional binding; throws TemporaryFailure naming the file.
class Stmt {
 public:
  Stmt(sqlite3* db, const fs::path& file, const char* sql) : db_(db), file_(file) {
    if (sqlite3_prepare_v2(db, sql, -1, &st_, nullptr) != SQLITE_OK) fail("prepare");
  }
  ~Stmt() { sqlite3_finalize(st_); }
  Stmt& bind(int i, const std::string& s) {
    sqlite3_bind_text(st_, i, s.c_str(), int(s.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& bind(int i, double v) {
    sqlite3_bind_double(st_, i, v);
    return *this;
  }
  Stmt& bind(int i, long long v) {
    sqlite3_bind_int64(st_, i, v);
    return *this;
  }
  Stmt& bind(int i, int v) { return bind(i, static_cast<long long>(v)); }
  bool step() {
    const int rc = sqlite3_step(st_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    fail("step");
    return false;
  }
  std::string text(int c) const {
    const auto* p = sqlite3_column_text(st_, c);
    return p ? std::string(reinterpret_cast<const char*>(p)) : std::string();
  }
  double real(int c) const { return sqlite3_column_double(st_, c); }
  long long integer(int c) const { return sqlite3_column_int64(st_, c); }

 private:
  [[noreturn]] void fail(const char* what) const { throw_sqlite(file_, what, sqlite3_extended_errcode(db_), sqlite3_errmsg(db_)); }
  sqlite3* db_;
  fs::path file_;
  sqlite3_stmt* st_ = nullptr;
};

constexpr const char* kSchema = R"(
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs(id INTEGER PRIMARY KEY, started REAL NOT NULL, finished REAL, status TEXT NOT NULL,
  command TEXT NOT NULL, config_hash TEXT NOT NULL, threads INTEGER NOT NULL, resumed INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS buildings(id TEXT PRIMARY KEY, dir TEXT NOT NULL, input_hash TEXT NOT NULL,
  config_hash TEXT NOT NULL, status TEXT NOT NULL, components INTEGER NOT NULL DEFAULT 0, placed INTEGER NOT NULL DEFAULT 0,
  rejected INTEGER NOT NULL DEFAULT 0, skipped INTEGER NOT NULL DEFAULT 0, seconds REAL NOT NULL DEFAULT 0,
  error TEXT NOT NULL DEFAULT '', summary TEXT NOT NULL DEFAULT '');
CREATE TABLE IF NOT EXISTS components(building TEXT NOT NULL, idx INTEGER NOT NULL, detection TEXT NOT NULL,
  code TEXT NOT NULL, status TEXT NOT NULL, reason TEXT NOT NULL, result TEXT NOT NULL, seconds REAL NOT NULL,
  run_id INTEGER NOT NULL, PRIMARY KEY(building, idx));
)";

}  // namespace

const char* to_string(BuildingStatus s) {
  switch (s) {
    case BuildingStatus::pending: return "pending";
    case BuildingStatus::done: return "done";
    case BuildingStatus::failed: return "failed";
  }
  return "pending";
}

std::optional<BuildingStatus> parse_building_status(std::string_view text) {
  for (BuildingStatus s : {BuildingStatus::pending, BuildingStatus::done, BuildingStatus::failed})
    if (text == to_string(s)) return s;
  return std::nullopt;
}

const char* to_string(RunStatus s) {
  switch (s) {
    case RunStatus::running: return "running";
    case RunStatus::finished: return "finished";
    case RunStatus::cancelled: return "cancelled";
    case RunStatus::failed: return "failed";
    case RunStatus::interrupted: return "interrupted";
  }
  return "running";
}

std::optional<RunStatus> parse_run_status(std::string_view text) {
  for (RunStatus s : {RunStatus::running, RunStatus::finished, RunStatus::cancelled, RunStatus::failed, RunStatus::interrupted})
    if (text == to_string(s)) return s;
  return std::nullopt;
}

bool Ledger::exists(const fs::path& out_dir) {
  std::error_code ec;
  return fs::exists(out_dir / kLedgerFile, ec);
}

Ledger::Ledger(const fs::path& out_dir, bool create) : file_(out_dir / kLedgerFile) {
  std::error_code ec;
  if (!create && !fs::exists(file_, ec)) throw MissingInput(file_, "no run ledger here (not a jishou run folder)");
  if (create) fs::create_directories(out_dir, ec);
  if (ec) throw_output_error(out_dir, "cannot create the output folder", ec.value());
  const int flags = create ? (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE) : SQLITE_OPEN_READWRITE;
  if (const int rc = sqlite3_open_v2(file_.c_str(), &db_, flags, nullptr); rc != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw_sqlite(file_, "open", rc, msg);
  }
  sqlite3_busy_timeout(db_, 5000);
  try {
    exec("PRAGMA journal_mode=WAL");
    exec("PRAGMA synchronous=NORMAL");
    exec(kSchema);
    Stmt s(db_, file_, "SELECT value FROM meta WHERE key='format'");
    if (s.step()) {
      if (s.text(0) != "jishou-ledger-1") throw DataError(file_, "not a jishou ledger (format " + s.text(0) + ")");
    } else {
      exec("INSERT INTO meta(key, value) VALUES('format', 'jishou-ledger-1')");
    }
  } catch (...) {
    sqlite3_close(db_);
    db_ = nullptr;
    throw;
  }
}

Ledger::~Ledger() {
  if (db_) sqlite3_close(db_);
}

void Ledger::exec(const char* sql) const {
  char* err = nullptr;
  if (const int rc = sqlite3_exec(db_, sql, nullptr, nullptr, &err); rc != SQLITE_OK) {
    const std::string msg = err ? err : sqlite3_errmsg(db_);
    sqlite3_free(err);
    throw_sqlite(file_, "statement", sqlite3_extended_errcode(db_), msg);
  }
}

long long Ledger::begin_run(const std::string& command, const std::string& config_hash, int threads, bool resumed) {
  Stmt s(db_, file_,
         "INSERT INTO runs(started, status, command, config_hash, threads, resumed) VALUES(?, 'running', ?, ?, ?, ?)");
  s.bind(1, now_s()).bind(2, command).bind(3, config_hash).bind(4, threads).bind(5, resumed ? 1 : 0).step();
  return sqlite3_last_insert_rowid(db_);
}

long long Ledger::add_run(const LedgerRun& r) {
  Stmt s(db_, file_,
         "INSERT INTO runs(id, started, finished, status, command, config_hash, threads, resumed) "
         "VALUES(?, ?, ?, ?, ?, ?, ?, ?)");
  if (r.id > 0) s.bind(1, r.id);  // unbound: NULL, a new id
  s.bind(2, r.started);
  if (r.finished > 0) s.bind(3, r.finished);
  s.bind(4, to_string(r.status)).bind(5, r.command).bind(6, r.config_hash).bind(7, r.threads).bind(8, r.resumed ? 1 : 0).step();
  return sqlite3_last_insert_rowid(db_);
}

int Ledger::mark_interrupted() {
  exec("UPDATE runs SET status = 'interrupted' WHERE status = 'running'");
  return sqlite3_changes(db_);
}

void Ledger::end_run(long long run_id, RunStatus status) {
  Stmt s(db_, file_, "UPDATE runs SET finished = ?, status = ? WHERE id = ?");
  s.bind(1, now_s()).bind(2, to_string(status)).bind(3, run_id).step();
}

namespace {
// A status column's value, or DataError naming the ledger: a status this version does not know.
template <typename T>
T status_of(std::optional<T> v, const fs::path& file, const char* what, const std::string& text) {
  if (!v) throw DataError(file, fmt::format("not a jishou ledger: unknown {} status '{}'", what, text));
  return *v;
}

LedgerBuilding building_row(const Stmt& s, const fs::path& file) {
  LedgerBuilding b;
  b.id = s.text(0);
  b.dir = s.text(1);
  b.input_hash = s.text(2);
  b.config_hash = s.text(3);
  b.status = status_of(parse_building_status(s.text(4)), file, "building", s.text(4));
  b.components = int(s.integer(5));
  b.placed = int(s.integer(6));
  b.rejected = int(s.integer(7));
  b.skipped = int(s.integer(8));
  b.seconds = s.real(9);
  b.error = s.text(10);
  b.summary = s.text(11);
  return b;
}
constexpr const char* kBuildingCols =
    "id, dir, input_hash, config_hash, status, components, placed, rejected, skipped, seconds, error, summary";
}  // namespace

std::optional<LedgerBuilding> Ledger::building(const std::string& id) const {
  Stmt s(db_, file_, fmt::format("SELECT {} FROM buildings WHERE id = ?", kBuildingCols).c_str());
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return building_row(s, file_);
}

std::vector<LedgerBuilding> Ledger::buildings() const {
  Stmt s(db_, file_, fmt::format("SELECT {} FROM buildings ORDER BY id", kBuildingCols).c_str());
  std::vector<LedgerBuilding> out;
  while (s.step()) out.push_back(building_row(s, file_));
  return out;
}

void Ledger::plan_building(const LedgerBuilding& b, bool keep_components) {
  exec("BEGIN IMMEDIATE");
  try {
    if (!keep_components) Stmt(db_, file_, "DELETE FROM components WHERE building = ?").bind(1, b.id).step();
    Stmt s(db_, file_,
           "INSERT OR REPLACE INTO buildings(id, dir, input_hash, config_hash, status, components) "
           "VALUES(?, ?, ?, ?, 'pending', ?)");
    s.bind(1, b.id).bind(2, b.dir).bind(3, b.input_hash).bind(4, b.config_hash).bind(5, b.components).step();
    exec("COMMIT");
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

void Ledger::finish_building(const LedgerBuilding& b) {
  Stmt s(db_, file_,
         "UPDATE buildings SET status = ?, components = ?, placed = ?, rejected = ?, skipped = ?, seconds = ?, "
         "error = ?, summary = ? WHERE id = ?");
  s.bind(1, to_string(b.status)).bind(2, b.components).bind(3, b.placed).bind(4, b.rejected).bind(5, b.skipped);
  s.bind(6, b.seconds).bind(7, b.error).bind(8, b.summary).bind(9, b.id).step();
}

std::vector<LedgerComponent> Ledger::components(const std::string& building) const {
  Stmt s(db_, file_,
         "SELECT building, idx, detection, code, status, reason, result, seconds, run_id FROM components "
         "WHERE building = ? ORDER BY idx");
  s.bind(1, building);
  std::vector<LedgerComponent> out;
  while (s.step()) {
    LedgerComponent c;
    c.building = s.text(0);
    c.index = int(s.integer(1));
    c.detection = s.text(2);
    c.code = s.text(3);
    c.status = status_of(parse_component_status(s.text(4)), file_, "component", s.text(4));
    c.reason = s.text(5);
    c.result = s.text(6);
    c.seconds = s.real(7);
    c.run_id = s.integer(8);
    out.push_back(std::move(c));
  }
  return out;
}

void Ledger::add_component(const LedgerComponent& c) {
  Stmt s(db_, file_,
         "INSERT OR REPLACE INTO components(building, idx, detection, code, status, reason, result, seconds, run_id) "
         "VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?)");
  s.bind(1, c.building).bind(2, c.index).bind(3, c.detection).bind(4, c.code).bind(5, to_string(c.status)).bind(6, c.reason);
  s.bind(7, c.result).bind(8, c.seconds).bind(9, c.run_id).step();
}

std::vector<LedgerRun> Ledger::runs() const {
  Stmt s(db_, file_,
         "SELECT id, started, IFNULL(finished, 0), status, command, config_hash, threads, resumed FROM runs ORDER BY id");
  std::vector<LedgerRun> out;
  while (s.step()) {
    LedgerRun r;
    r.id = s.integer(0);
    r.started = s.real(1);
    r.finished = s.real(2);
    r.status = status_of(parse_run_status(s.text(3)), file_, "run", s.text(3));
    r.command = s.text(4);
    r.config_hash = s.text(5);
    r.threads = int(s.integer(6));
    r.resumed = s.integer(7) != 0;
    out.push_back(r);
  }
  return out;
}

}  // namespace jishou
