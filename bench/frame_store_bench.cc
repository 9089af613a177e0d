// Compares the two frame stores on a synthetic survey and times bulk stream
// inserts; docs/storage.md records the figures and the choice they support.
//
//   rfs_frame_store_bench [--frames N] [--odometry-rows N] [--dir PATH]
//
// Frames are deterministic pseudo-random bytes (so that neither store can
// compress them, like JPEG and PNG payloads) with sizes drawn around those of
// a 640x480 JPEG (about 60 KB) and a 16-bit depth PNG (about 300 KB). Reads
// run with the page cache warm: dropping it needs root.

#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "core/records.h"
#include "storage/database.h"
#include "storage/frame_store.h"
#include "storage/sha256.h"
#include "storage/survey_store.h"

namespace rfs::storage {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

struct Frame {
  std::string rgb;
  std::string depth;
  std::string rgb_sha256;
  std::string depth_sha256;
};

std::string RandomBytes(std::mt19937_64& rng, size_t size) {
  std::string out(size, '\0');
  for (size_t i = 0; i < size; i += 8) {
    uint64_t v = rng();
    for (size_t b = 0; b < 8 && i + b < size; ++b, v >>= 8)
      out[i + b] = static_cast<char>(v & 0xff);
  }
  return out;
}

std::vector<Frame> MakeFrames(int count) {
  std::mt19937_64 rng(20120423);
  std::normal_distribution<double> rgb_kb(60, 4);
  std::normal_distribution<double> depth_kb(300, 15);
  std::vector<Frame> frames(count);
  for (Frame& f : frames) {
    f.rgb = RandomBytes(rng, static_cast<size_t>(rgb_kb(rng) * 1000));
    f.depth = RandomBytes(rng, static_cast<size_t>(depth_kb(rng) * 1000));
    f.rgb_sha256 = Sha256Hex(f.rgb);
    f.depth_sha256 = Sha256Hex(f.depth);
  }
  return frames;
}

// Space the medium allocates under `path` (files and directories).
uint64_t DiskBytes(const fs::path& path) {
  uint64_t total = 0;
  auto add = [&](const fs::path& p) {
    struct stat st {};
    if (::lstat(p.c_str(), &st) == 0)
      total += static_cast<uint64_t>(st.st_blocks) * 512;
  };
  add(path);
  if (fs::is_directory(path)) {
    for (const auto& entry : fs::recursive_directory_iterator(path))
      add(entry.path());
  }
  return total;
}

[[noreturn]] void Die(const Status& s, const char* what) {
  std::fprintf(stderr, "%s: %s\n", what, s.ToString().c_str());
  std::exit(1);
}

void Check(const Status& s, const char* what) {
  if (!s.ok()) Die(s, what);
}

struct Result {
  std::string name;
  double ingest_s = 0;
  double read_s = 0;
  double checkpoint_s = 0;  // Part of ingest_s.
  uint64_t disk_bytes = 0;
};

// Stores every frame's two images, then reads them all back in frame order.
// `commit` runs after the puts (inside the ingest time).
Result Run(const std::string& name,
           FrameStore& store,
           const std::vector<Frame>& frames,
           const std::function<void()>& begin,
           const std::function<void()>& commit) {
  Result r;
  r.name = name;
  const auto start = Clock::now();
  begin();
  for (const Frame& f : frames) {
    Check(store.PutBytes(f.rgb_sha256, f.rgb).status(), "put rgb");
    Check(store.PutBytes(f.depth_sha256, f.depth).status(), "put depth");
  }
  commit();
  r.ingest_s = SecondsSince(start);
  const auto read_start = Clock::now();
  uint64_t read_bytes = 0;
  for (const Frame& f : frames) {
    auto rgb = store.Get(f.rgb_sha256);
    auto depth = store.Get(f.depth_sha256);
    if (!rgb.ok()) Die(rgb.status(), "get rgb");
    if (!depth.ok()) Die(depth.status(), "get depth");
    read_bytes += rgb->size() + depth->size();
  }
  r.read_s = SecondsSince(read_start);
  auto total = store.TotalBytes();
  if (!total.ok()) Die(total.status(), "total bytes");
  if (read_bytes != *total) {
    std::fprintf(stderr,
                 "read %llu bytes, store holds %llu\n",
                 static_cast<unsigned long long>(read_bytes),
                 static_cast<unsigned long long>(*total));
    std::exit(1);
  }
  return r;
}

Result RunFileStore(const std::string& name,
                    const fs::path& root,
                    bool batch,
                    const std::vector<Frame>& frames) {
  FileFrameStore store(root);
  Result r = Run(
      name,
      store,
      frames,
      [&] {
        if (batch) store.BeginBatch();
      },
      [&] { Check(store.EndBatch(), "end batch"); });
  r.disk_bytes = DiskBytes(root);
  return r;
}

Result RunSqliteStore(const std::string& name,
                      const fs::path& db_path,
                      OpenOptions::Synchronous sync,
                      bool one_transaction,
                      int64_t mmap_bytes,
                      const std::vector<Frame>& frames) {
  Result r;
  {
    OpenOptions options;
    options.synchronous = sync;
    auto db = Database::Open(db_path, options);
    if (!db.ok()) Die(db.status(), "open");
    if (mmap_bytes > 0) {
      Check(db->Exec("PRAGMA mmap_size = " + std::to_string(mmap_bytes)),
            "mmap_size");
    }
    SqliteBlobFrameStore store(*db);
    std::optional<Transaction> tx;
    double checkpoint_s = 0;
    r = Run(
        name,
        store,
        frames,
        [&] {
          if (!one_transaction) return;
          auto t = Transaction::Begin(*db);
          if (!t.ok()) Die(t.status(), "begin");
          tx.emplace(std::move(*t));
        },
        [&] {
          if (tx) Check(tx->Commit(), "commit");
          // In WAL mode every page is written twice: into the WAL at commit
          // and into the database file at the checkpoint. The checkpoint is
          // part of the ingest's cost, and reads from the WAL are slower
          // than from the database file.
          auto start = Clock::now();
          Check(db->Exec("PRAGMA wal_checkpoint(TRUNCATE)"), "checkpoint");
          checkpoint_s = SecondsSince(start);
        });
    r.checkpoint_s = checkpoint_s;
  }
  // Closed: the WAL is checkpointed into the database file and removed.
  r.disk_bytes = DiskBytes(db_path) + DiskBytes(db_path.string() + "-wal") +
                 DiskBytes(db_path.string() + "-shm");
  return r;
}

void BenchOdometry(const fs::path& dir, int rows) {
  auto db = Database::Open(dir / "odometry.db");
  if (!db.ok()) Die(db.status(), "open");
  SurveyStore store(*db);
  std::vector<OdometrySample> samples(rows);
  for (int i = 0; i < rows; ++i)
    samples[i] = {Time::FromNs(int64_t{i} * 10'000'000), 0.002 * i};
  SurveyRecord record;
  record.id = SurveyId("bench");
  record.bundle_sha256 = std::string(64, '0');

  auto start = Clock::now();
  {
    auto tx = Transaction::Begin(*db);
    if (!tx.ok()) Die(tx.status(), "begin");
    auto key = store.InsertSurvey(record);
    if (!key.ok()) Die(key.status(), "insert survey");
    Check(store.Append<streams::Odometry>(*key, samples), "append odometry");
    Check(tx->Commit(), "commit");
  }
  const double insert_s = SecondsSince(start);

  start = Clock::now();
  size_t seen = 0;
  Check(store.ForEach<streams::Odometry>(
            record.id,
            {},
            [&](std::span<const OdometrySample> batch) {
              seen += batch.size();
              return Status::Ok();
            }),
        "read odometry");
  const double read_s = SecondsSince(start);
  if (seen != samples.size()) {
    std::fprintf(stderr, "read %zu of %zu rows\n", seen, samples.size());
    std::exit(1);
  }

  start = Clock::now();
  Check(store.Delete(record.id), "delete");
  const double delete_s = SecondsSince(start);
  const std::string what = std::to_string(rows) + " odometry rows";
  rfs::bench::Emit(
      {"storage", "insert + commit, " + what, rows / insert_s, "rows/s"});
  rfs::bench::Emit({"storage", "stream back, " + what, read_s, "s"});
  rfs::bench::Emit({"storage", "cascade delete, " + what, delete_s, "s"});
}

int Main(int argc, char** argv) {
  int frame_count = 1000;
  int odometry_rows = 1'000'000;
  fs::path dir;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--frames" && i + 1 < argc) {
      frame_count = std::atoi(argv[++i]);
    } else if (arg == "--odometry-rows" && i + 1 < argc) {
      odometry_rows = std::atoi(argv[++i]);
    } else if (arg == "--dir" && i + 1 < argc) {
      dir = argv[++i];
    } else {
      std::fprintf(stderr,
                   "usage: %s [--frames N] [--odometry-rows N] [--dir PATH]\n",
                   argv[0]);
      return 2;
    }
  }
  if (frame_count <= 0 || odometry_rows <= 0) {
    std::fprintf(stderr, "--frames and --odometry-rows must be > 0\n");
    return 2;
  }
  if (dir.empty()) {
    dir = fs::temp_directory_path() /
          ("rfs-frame-store-bench-" + std::to_string(::getpid()));
  }
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_empty(dir, ec)) {
    std::fprintf(stderr, "%s must be empty or absent\n", dir.c_str());
    return 2;
  }
  fs::create_directories(dir);

  std::fprintf(
      stderr, "frame_store_bench: generating %d frames\n", frame_count);
  const std::vector<Frame> frames = MakeFrames(frame_count);
  uint64_t payload = 0;
  for (const Frame& f : frames) payload += f.rgb.size() + f.depth.size();
  std::fprintf(stderr,
               "frame_store_bench: %d RGB + %d depth objects, %.1f MB\n",
               frame_count,
               frame_count,
               payload / 1e6);

  std::vector<Result> results;
  results.push_back(RunFileStore(
      "file store (fsync per object)", dir / "file-store", false, frames));
  results.push_back(RunFileStore("file store (batch, one syncfs)",
                                 dir / "file-store-batch",
                                 true,
                                 frames));
  results.push_back(RunSqliteStore("sqlite blobs, 1 tx, NORMAL",
                                   dir / "blobs-normal.db",
                                   OpenOptions::Synchronous::kNormal,
                                   true,
                                   0,
                                   frames));
  results.push_back(RunSqliteStore("sqlite blobs, 1 tx, NORMAL, mmap",
                                   dir / "blobs-mmap.db",
                                   OpenOptions::Synchronous::kNormal,
                                   true,
                                   int64_t{1} << 30,
                                   frames));
  results.push_back(RunSqliteStore("sqlite blobs, 1 tx, FULL",
                                   dir / "blobs-full.db",
                                   OpenOptions::Synchronous::kFull,
                                   true,
                                   0,
                                   frames));
  results.push_back(RunSqliteStore("sqlite blobs, tx per put, FULL",
                                   dir / "blobs-autocommit.db",
                                   OpenOptions::Synchronous::kFull,
                                   false,
                                   0,
                                   frames));

  for (const Result& r : results) {
    const std::string what =
        r.name + ", " + std::to_string(frame_count) + " frames";
    rfs::bench::Emit(
        {"storage", "put " + what, payload / 1e6 / r.ingest_s, "MB/s"});
    rfs::bench::Emit({"storage", "read all " + what, r.read_s, "s"});
    rfs::bench::Emit({"storage",
                      "disk overhead " + what,
                      100.0 * (static_cast<double>(r.disk_bytes) / payload - 1),
                      "%"});
  }

  BenchOdometry(dir, odometry_rows);
  fs::remove_all(dir, ec);
  return 0;
}

}  // namespace
}  // namespace rfs::storage

int main(int argc, char** argv) { return rfs::storage::Main(argc, argv); }
