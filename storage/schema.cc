#include "storage/schema.h"

#include <string>
#include <utility>

#include "core/streams.h"
#include "storage/sql_dialect.h"
#include "storage/stream_tables.h"

namespace rfs::storage {
namespace {

// Version 1: surveys and their sensor streams, and the SQLite frame store.
// Conventions that later versions keep:
// - every table has an INTEGER PRIMARY KEY `key` (the rowid, the cheapest
//   key SQLite has) and is STRICT, so a value of the wrong type is refused
//   instead of being stored as text;
// - stream rows point at their survey with ON DELETE CASCADE, so deleting a
//   survey is one statement;
// - streams are indexed on (survey, t_ns); the rowid that SQLite appends to
//   every index entry keeps rows with equal times in insertion order;
// - units are in column names; times are int64 nanoseconds since the epoch.
constexpr std::string_view kSchemaV1 = R"sql(
CREATE TABLE surveys (
  key INTEGER PRIMARY KEY,
  survey_id TEXT NOT NULL UNIQUE,
  bundle_sha256 TEXT NOT NULL,
  manifest_json TEXT NOT NULL,
  robot_id TEXT NOT NULL,
  building TEXT NOT NULL,
  floor TEXT NOT NULL,
  start_time_ns INTEGER NOT NULL,
  end_time_ns INTEGER NOT NULL,
  duration_s REAL NOT NULL,
  frame_count INTEGER NOT NULL CHECK (frame_count >= 0),
  odometry_count INTEGER NOT NULL CHECK (odometry_count >= 0),
  wifi_scan_count INTEGER NOT NULL CHECK (wifi_scan_count >= 0),
  distinct_bssids INTEGER NOT NULL CHECK (distinct_bssids >= 0),
  landmark_count INTEGER NOT NULL CHECK (landmark_count >= 0),
  scan_count INTEGER NOT NULL CHECK (scan_count >= 0),
  distance_m REAL NOT NULL,
  has_groundtruth INTEGER NOT NULL CHECK (has_groundtruth IN (0, 1)),
  bundle_bytes INTEGER NOT NULL CHECK (bundle_bytes >= 0),
  ingested_at_ns INTEGER NOT NULL
) STRICT;
CREATE INDEX surveys_by_bundle ON surveys (bundle_sha256);
CREATE INDEX surveys_by_ingest ON surveys (ingested_at_ns, survey_id);

CREATE TABLE odometry (
  key INTEGER PRIMARY KEY,
  survey INTEGER NOT NULL REFERENCES surveys (key) ON DELETE CASCADE,
  t_ns INTEGER NOT NULL,
  distance_m REAL NOT NULL
) STRICT;
CREATE INDEX odometry_by_time ON odometry (survey, t_ns);

CREATE TABLE odometry_poses (
  key INTEGER PRIMARY KEY,
  survey INTEGER NOT NULL REFERENCES surveys (key) ON DELETE CASCADE,
  t_ns INTEGER NOT NULL,
  x_m REAL NOT NULL,
  y_m REAL NOT NULL,
  theta_rad REAL NOT NULL
) STRICT;
CREATE INDEX odometry_poses_by_time ON odometry_poses (survey, t_ns);

CREATE TABLE wheel_encoders (
  key INTEGER PRIMARY KEY,
  survey INTEGER NOT NULL REFERENCES surveys (key) ON DELETE CASCADE,
  t_ns INTEGER NOT NULL,
  left_ticks INTEGER NOT NULL,
  right_ticks INTEGER NOT NULL
) STRICT;
CREATE INDEX wheel_encoders_by_time ON wheel_encoders (survey, t_ns);

CREATE TABLE commands (
  key INTEGER PRIMARY KEY,
  survey INTEGER NOT NULL REFERENCES surveys (key) ON DELETE CASCADE,
  t_ns INTEGER NOT NULL,
  command TEXT NOT NULL
    CHECK (command IN ('stop', 'forward', 'backward', 'left', 'right'))
) STRICT;
CREATE INDEX commands_by_time ON commands (survey, t_ns);

CREATE TABLE frames (
  key INTEGER PRIMARY KEY,
  survey INTEGER NOT NULL REFERENCES surveys (key) ON DELETE CASCADE,
  idx INTEGER NOT NULL CHECK (idx >= 0),
  t_ns INTEGER NOT NULL,
  rgb_sha256 TEXT NOT NULL,
  depth_sha256 TEXT NOT NULL,
  rgb_name TEXT NOT NULL,
  depth_name TEXT NOT NULL,
  UNIQUE (survey, idx)
) STRICT;
CREATE INDEX frames_by_time ON frames (survey, t_ns);
-- Frame store objects are shared by content between surveys: these answer
-- "does anything still refer to this object?" before it is removed.
CREATE INDEX frames_by_rgb ON frames (rgb_sha256);
CREATE INDEX frames_by_depth ON frames (depth_sha256);

CREATE TABLE wifi_scans (
  key INTEGER PRIMARY KEY,
  survey INTEGER NOT NULL REFERENCES surveys (key) ON DELETE CASCADE,
  t_ns INTEGER NOT NULL
) STRICT;
CREATE INDEX wifi_scans_by_time ON wifi_scans (survey, t_ns);

CREATE TABLE wifi_readings (
  key INTEGER PRIMARY KEY,
  scan INTEGER NOT NULL REFERENCES wifi_scans (key) ON DELETE CASCADE,
  bssid INTEGER NOT NULL CHECK (bssid BETWEEN 0 AND 281474976710655),
  ssid TEXT NOT NULL,
  freq_mhz INTEGER NOT NULL,
  rssi_dbm REAL NOT NULL,
  noise_dbm REAL
) STRICT;
CREATE INDEX wifi_readings_by_scan ON wifi_readings (scan);

CREATE TABLE sonar (
  key INTEGER PRIMARY KEY,
  survey INTEGER NOT NULL REFERENCES surveys (key) ON DELETE CASCADE,
  t_ns INTEGER NOT NULL,
  sensor INTEGER NOT NULL,
  range_m REAL NOT NULL
) STRICT;
CREATE INDEX sonar_by_time ON sonar (survey, t_ns);

CREATE TABLE scans (
  key INTEGER PRIMARY KEY,
  survey INTEGER NOT NULL REFERENCES surveys (key) ON DELETE CASCADE,
  t_ns INTEGER NOT NULL,
  angle_min_rad REAL NOT NULL,
  angle_increment_rad REAL NOT NULL,
  max_range_m REAL NOT NULL,
  -- Little-endian IEEE float32 per beam, metres; NaN and Inf survive.
  ranges BLOB NOT NULL CHECK (length(ranges) % 4 = 0)
) STRICT;
CREATE INDEX scans_by_time ON scans (survey, t_ns);

CREATE TABLE groundtruth (
  key INTEGER PRIMARY KEY,
  survey INTEGER NOT NULL REFERENCES surveys (key) ON DELETE CASCADE,
  t_ns INTEGER NOT NULL,
  x_m REAL NOT NULL,
  y_m REAL NOT NULL,
  z_m REAL NOT NULL,
  qx REAL NOT NULL,
  qy REAL NOT NULL,
  qz REAL NOT NULL,
  qw REAL NOT NULL
) STRICT;
CREATE INDEX groundtruth_by_time ON groundtruth (survey, t_ns);

CREATE TABLE landmarks (
  key INTEGER PRIMARY KEY,
  survey INTEGER NOT NULL REFERENCES surveys (key) ON DELETE CASCADE,
  landmark_id INTEGER NOT NULL,
  text TEXT NOT NULL,
  x_m REAL NOT NULL,
  y_m REAL NOT NULL,
  theta_rad REAL NOT NULL,
  size_m REAL CHECK (size_m IS NULL OR size_m > 0),
  UNIQUE (survey, landmark_id)
) STRICT;

-- The SQLite frame store (storage/frame_store.h). `data` is the last column
-- so that reading the key and size never touches its overflow pages.
CREATE TABLE blobs (
  sha256 TEXT PRIMARY KEY CHECK (length(sha256) = 64),
  size_bytes INTEGER NOT NULL CHECK (size_bytes >= 0),
  data BLOB NOT NULL
) STRICT;
)sql";

// Version 2: what the server keeps: API tokens, the job queue,
// resumable uploads and the runs that SLAM variants will fill.
// - tokens hold only the SHA-256 of the secret; a name is unique among the
//   tokens that are not revoked;
// - jobs are claimed with one UPDATE ... RETURNING (atomic across
//   connections and processes); `not_before_ns` delays a retry;
// - an upload's `offset_bytes` is the last offset the server persisted,
//   never ahead of the bytes it verified and synced (docs/api.md,
//   "Durability"); `state` follows receiving -> complete | failed | expired,
//   and a terminated upload's row is deleted;
// - runs are the minimal table the run API validates against; the SLAM issues
//   add their results in later versions.
constexpr std::string_view kSchemaV2 = R"sql(
CREATE TABLE tokens (
  key INTEGER PRIMARY KEY,
  name TEXT NOT NULL CHECK (length(name) BETWEEN 1 AND 64),
  scope TEXT NOT NULL CHECK (scope IN ('upload', 'analyst', 'locate', 'admin')),
  token_sha256 TEXT NOT NULL UNIQUE CHECK (length(token_sha256) = 64),
  created_at_ns INTEGER NOT NULL,
  revoked_at_ns INTEGER
) STRICT;
CREATE UNIQUE INDEX tokens_active_name ON tokens (name)
  WHERE revoked_at_ns IS NULL;

CREATE TABLE jobs (
  key INTEGER PRIMARY KEY,
  kind TEXT NOT NULL CHECK (length(kind) BETWEEN 1 AND 64),
  params_json TEXT NOT NULL,
  state TEXT NOT NULL
    CHECK (state IN ('queued', 'running', 'done', 'failed', 'cancelled')),
  progress REAL NOT NULL DEFAULT 0 CHECK (progress BETWEEN 0 AND 1),
  stage TEXT NOT NULL DEFAULT '',
  attempts INTEGER NOT NULL DEFAULT 0 CHECK (attempts >= 0),
  max_attempts INTEGER NOT NULL CHECK (max_attempts >= 1),
  cancel_requested INTEGER NOT NULL DEFAULT 0
    CHECK (cancel_requested IN (0, 1)),
  worker TEXT,
  heartbeat_at_ns INTEGER,
  result_json TEXT,
  error_json TEXT,
  owner_token INTEGER REFERENCES tokens (key) ON DELETE SET NULL,
  created_at_ns INTEGER NOT NULL,
  started_at_ns INTEGER,
  finished_at_ns INTEGER,
  not_before_ns INTEGER NOT NULL DEFAULT 0
) STRICT;
CREATE INDEX jobs_by_state ON jobs (state, kind, key);

CREATE TABLE uploads (
  key INTEGER PRIMARY KEY,
  upload_id TEXT NOT NULL UNIQUE CHECK (length(upload_id) = 32),
  length_bytes INTEGER NOT NULL CHECK (length_bytes > 0),
  offset_bytes INTEGER NOT NULL DEFAULT 0
    CHECK (offset_bytes BETWEEN 0 AND length_bytes),
  sha256 TEXT NOT NULL CHECK (length(sha256) = 64),
  filename TEXT NOT NULL,
  metadata TEXT NOT NULL,
  state TEXT NOT NULL
    CHECK (state IN ('receiving', 'complete', 'failed', 'expired')),
  owner_token INTEGER REFERENCES tokens (key) ON DELETE SET NULL,
  job INTEGER REFERENCES jobs (key) ON DELETE SET NULL,
  error_json TEXT,
  created_at_ns INTEGER NOT NULL,
  updated_at_ns INTEGER NOT NULL,
  expires_at_ns INTEGER NOT NULL,
  completed_at_ns INTEGER
) STRICT;
CREATE INDEX uploads_by_state ON uploads (state, expires_at_ns);
CREATE INDEX uploads_by_sha256 ON uploads (sha256);
CREATE INDEX uploads_by_job ON uploads (job);

CREATE TABLE runs (
  key INTEGER PRIMARY KEY,
  survey INTEGER NOT NULL REFERENCES surveys (key) ON DELETE CASCADE,
  variant TEXT NOT NULL,
  spec_json TEXT NOT NULL,
  seed INTEGER NOT NULL,
  state TEXT NOT NULL
    CHECK (state IN ('queued', 'running', 'done', 'failed', 'cancelled')),
  job INTEGER REFERENCES jobs (key) ON DELETE SET NULL,
  created_at_ns INTEGER NOT NULL
) STRICT;
CREATE INDEX runs_by_survey ON runs (survey, key);
)sql";

// Version 3: what a run produces (the online-stage issue and every SLAM
// variant after it).
// - run_poses holds a run's trajectory in the run's own `map` frame and, when
//   the variant registers it, in the `building` frame; each pose says which
//   source gave it (the online stage's bearing switch, an RGB-D fallback);
// - run_artifacts holds a run's other outputs by name (an occupancy grid as
//   PGM+YAML, a point cloud as PLY, a pose graph as g2o), small enough for
//   blobs: a 2,000 x 2,000 grid is 4 MB;
// - a run derived from another (a `+qr` variant) names its source run.
constexpr std::string_view kSchemaV3 = R"sql(
ALTER TABLE runs ADD COLUMN source_run INTEGER
  REFERENCES runs (key) ON DELETE SET NULL;
ALTER TABLE runs ADD COLUMN code_version TEXT NOT NULL DEFAULT '';
ALTER TABLE runs ADD COLUMN summary_json TEXT NOT NULL DEFAULT '{}';
ALTER TABLE runs ADD COLUMN metrics_json TEXT NOT NULL DEFAULT '{}';
ALTER TABLE runs ADD COLUMN finished_at_ns INTEGER;

CREATE TABLE run_poses (
  run INTEGER NOT NULL REFERENCES runs (key) ON DELETE CASCADE,
  frame TEXT NOT NULL CHECK (frame IN ('map', 'building')),
  seq INTEGER NOT NULL,
  t_ns INTEGER NOT NULL,
  x REAL NOT NULL, y REAL NOT NULL, z REAL NOT NULL,
  qx REAL NOT NULL, qy REAL NOT NULL, qz REAL NOT NULL, qw REAL NOT NULL,
  source TEXT NOT NULL,
  PRIMARY KEY (run, frame, seq)
) STRICT, WITHOUT ROWID;

CREATE TABLE run_artifacts (
  run INTEGER NOT NULL REFERENCES runs (key) ON DELETE CASCADE,
  name TEXT NOT NULL CHECK (length(name) BETWEEN 1 AND 128),
  media_type TEXT NOT NULL,
  bytes BLOB NOT NULL,
  PRIMARY KEY (run, name)
) STRICT, WITHOUT ROWID;
)sql";

// Version 4: fingerprint maps.
// - A map is built from one run's trajectory by a `fingerprint-map` job, or
//   combined from other maps; `state` follows its job (a combined map is
//   ready at once). The map itself is one CBOR blob (sites, per-AP SNR
//   histograms): the server loads ready maps whole into memory and never
//   reads them per request, so there is nothing to gain from rows per site.
// - `version` grows on every write, so caches and ETags can key on it.
constexpr std::string_view kSchemaV4 = R"sql(
CREATE TABLE fingerprint_maps (
  key INTEGER PRIMARY KEY,
  survey INTEGER NOT NULL REFERENCES surveys (key) ON DELETE CASCADE,
  run INTEGER REFERENCES runs (key) ON DELETE SET NULL,
  name TEXT NOT NULL CHECK (length(name) BETWEEN 1 AND 200),
  frame TEXT NOT NULL CHECK (frame IN ('map', 'building')),
  state TEXT NOT NULL CHECK (state IN ('queued', 'running', 'done', 'failed',
                                       'cancelled')),
  job INTEGER REFERENCES jobs (key) ON DELETE SET NULL,
  options_json TEXT NOT NULL DEFAULT '{}',
  summary_json TEXT NOT NULL DEFAULT '{}',
  site_count INTEGER NOT NULL DEFAULT 0,
  ap_count INTEGER NOT NULL DEFAULT 0,
  version INTEGER NOT NULL DEFAULT 0,
  created_at_ns INTEGER NOT NULL,
  finished_at_ns INTEGER,
  map_cbor BLOB
) STRICT;
CREATE INDEX fingerprint_maps_by_survey ON fingerprint_maps (survey);
)sql";

constexpr Migration kMigrations[] = {
    {1, "surveys, sensor streams and the blob frame store", kSchemaV1},
    {2, "tokens, jobs, uploads and runs", kSchemaV2},
    {3,
     "run results: trajectories, artifacts, summaries and metrics",
     kSchemaV3},
    {4, "fingerprint maps", kSchemaV4},
};

}  // namespace

std::span<const Migration> SchemaMigrations() { return kMigrations; }

int LatestSchemaVersion() { return SchemaMigrations().back().version; }

namespace {

// Any number will do, as long as nothing else in the database uses it.
constexpr int64_t kSchemaLockId = 0x7266'7375'7276;  // "rfsurv"

bool IsPostgres(const Database& db) {
  return db.backend() == SqlBackend::kPostgres;
}

}  // namespace

StatusOr<bool> TableExists(Database& db, std::string_view table) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db.Prepare(IsPostgres(db)
                     ? "SELECT COUNT(*) FROM pg_catalog.pg_tables WHERE "
                       "schemaname = current_schema() AND tablename = ?"
                     : "SELECT COUNT(*) FROM sqlite_schema WHERE type = "
                       "'table' AND name = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, table));
  RFS_ASSIGN_OR_RETURN(const bool row, stmt.Step());
  return row && stmt.ColumnInt64(0) > 0;
}

StatusOr<int> SchemaVersion(Database& db) {
  if (!IsPostgres(db)) {
    RFS_ASSIGN_OR_RETURN(const int64_t version,
                         db.QueryInt64("PRAGMA user_version"));
    return static_cast<int>(version);
  }
  RFS_ASSIGN_OR_RETURN(const bool exists, TableExists(db, "schema_version"));
  if (!exists) return 0;
  RFS_ASSIGN_OR_RETURN(
      const int64_t version,
      db.QueryInt64("SELECT COALESCE(MAX(version), 0) FROM schema_version"));
  return static_cast<int>(version);
}

Status SetSchemaVersion(Database& db, int version) {
  const std::string n = std::to_string(version);
  if (!IsPostgres(db)) return db.Exec("PRAGMA user_version = " + n);
  return db.Exec(
      "CREATE TABLE IF NOT EXISTS schema_version (version BIGINT NOT NULL);"
      "DELETE FROM schema_version;"
      "INSERT INTO schema_version (version) VALUES (" +
      n + ")");
}

StatusOr<SchemaLock> SchemaLock::Acquire(Database& db) {
  if (!IsPostgres(db)) return SchemaLock(nullptr);
  RFS_RETURN_IF_ERROR(db.Exec("SELECT pg_advisory_lock(" +
                              std::to_string(kSchemaLockId) + ")"));
  return SchemaLock(&db);
}

SchemaLock::SchemaLock(SchemaLock&& other) noexcept
    : db_(std::exchange(other.db_, nullptr)) {}

SchemaLock::~SchemaLock() {
  // A lost connection releases the lock on the server by itself.
  if (db_ != nullptr) {
    (void)db_->Exec("SELECT pg_advisory_unlock(" +
                    std::to_string(kSchemaLockId) + ")");
  }
}

Status Migrate(Database& db) {
  RFS_RETURN_IF_ERROR(Migrate(db, SchemaMigrations()));
  return CreateMissingStreamTables<streams::BuiltinStreams>(db);
}

namespace {

// The first row that PRAGMA foreign_key_check reports, as an error. SQLite
// only: PostgreSQL enforces foreign keys during the step already.
Status CheckForeignKeys(Database& db) {
  if (IsPostgres(db)) return Status::Ok();
  RFS_ASSIGN_OR_RETURN(Statement check, db.Prepare("PRAGMA foreign_key_check"));
  RFS_ASSIGN_OR_RETURN(const bool dangling, check.Step());
  if (!dangling) return Status::Ok();
  return FailedPreconditionError(
      "row " + std::to_string(check.ColumnInt64(1)) + " of table " +
      std::string(check.ColumnText(0)) + " refers to a missing row of " +
      std::string(check.ColumnText(2)));
}

Status ApplyStep(Database& db, const Migration& step) {
  RFS_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(db));
  // Another connection may have applied the step while this one waited
  // for the write lock.
  RFS_ASSIGN_OR_RETURN(const int now, SchemaVersion(db));
  if (now >= step.version) return Status::Ok();
  const std::string sql = IsPostgres(db) ? RenderDdl(step.sql, kPostgresDialect)
                                         : std::string(step.sql);
  RFS_RETURN_IF_ERROR(db.Exec(sql));
  RFS_RETURN_IF_ERROR(CheckForeignKeys(db));
  RFS_RETURN_IF_ERROR(SetSchemaVersion(db, step.version));
  return tx.Commit();
}

Status ApplySteps(Database& db, std::span<const Migration> steps, int current) {
  for (const Migration& step : steps) {
    if (step.version <= current) continue;
    if (Status s = ApplyStep(db, step); !s.ok()) {
      return s.WithContext("schema migration to version " +
                           std::to_string(step.version) + " (" +
                           std::string(step.description) + ")");
    }
  }
  return Status::Ok();
}

// SQLite's procedure for schema changes: with foreign keys enforced, a step
// that rebuilds a parent table (create new, copy, drop old, rename) would
// cascade the DROP into every child row. Enforcement is off while steps run
// (the pragma cannot change inside a transaction) and each step must leave
// no dangling reference before it commits. PostgreSQL alters tables in
// place and checks every reference as it is made.
Status ApplyStepsWithoutForeignKeys(Database& db,
                                    std::span<const Migration> steps,
                                    int current) {
  if (IsPostgres(db)) return ApplySteps(db, steps, current);
  RFS_ASSIGN_OR_RETURN(const int64_t enforced,
                       db.QueryInt64("PRAGMA foreign_keys"));
  RFS_RETURN_IF_ERROR(db.Exec("PRAGMA foreign_keys=OFF"));
  const Status applied = ApplySteps(db, steps, current);
  const Status restored = db.Exec(enforced != 0 ? "PRAGMA foreign_keys=ON"
                                                : "PRAGMA foreign_keys=OFF");
  RFS_RETURN_IF_ERROR(applied);
  return restored;
}

}  // namespace

Status Migrate(Database& db, std::span<const Migration> steps) {
  for (size_t i = 0; i < steps.size(); ++i) {
    if (steps[i].version != static_cast<int>(i) + 1) {
      return InternalError("migration step " + std::to_string(i) +
                           " has version " + std::to_string(steps[i].version) +
                           "; steps must be numbered 1, 2, ... without gaps");
    }
  }
  if (db.InTransaction()) {
    return FailedPreconditionError(
        "Migrate must not run inside a transaction: each step has its own");
  }
  const int known = steps.empty() ? 0 : steps.back().version;
  RFS_ASSIGN_OR_RETURN(const int current, SchemaVersion(db));
  if (current > known) {
    return FailedPreconditionError(
        "database schema version " + std::to_string(current) +
        " is newer than this build of rfsurvey knows (" +
        std::to_string(known) +
        "); it was written by a newer version: upgrade rfsurvey, do not "
        "downgrade the database");
  }
  if (current == known) return Status::Ok();
  RFS_ASSIGN_OR_RETURN(SchemaLock lock, SchemaLock::Acquire(db));
  return ApplyStepsWithoutForeignKeys(db, steps, current);
}

}  // namespace rfs::storage
