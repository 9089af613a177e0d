#ifndef RFS_STORAGE_FRAME_STORE_H_
#define RFS_STORAGE_FRAME_STORE_H_

#include <cstdint>
#include <filesystem>
#include <functional>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_set>

#include "core/status.h"
#include "core/time.h"
#include "storage/database.h"

namespace rfs::storage {

// One object of a store, as a listing reports it.
struct StoredObject {
  std::string sha256;
  uint64_t size_bytes = 0;
  // When it was last written or put again: a put of an object that is
  // already there refreshes it (or, in S3, sends it again once it is an hour
  // old), so that the garbage collector's grace period (storage/gc.h) counts
  // from the last ingest that wanted it.
  Time written;
};

// A content-addressed store for image bytes: every object is named by the
// SHA-256 of its bytes (64 lower-case hex digits; anything else is
// kInvalidArgument), so storing the same image twice keeps one copy and a
// name can never point at other bytes. Objects are immutable.
//
// Errors common to all calls: kInvalidArgument for a malformed key, kIoError
// (or kResourceExhausted when the disk is full) for the medium, kDataLoss
// when bytes do not hash to the key they are stored under.
class FrameStore {
 public:
  virtual ~FrameStore() = default;

  // Stores the contents of `file` under `sha256` after checking that they
  // hash to it (kDataLoss if not; nothing is stored). With `move` the file is
  // handed over: it is renamed into the store when it can be and removed
  // otherwise, also when the object was already present. Returns true when
  // the object is new, false when it was already stored. kNotFound when
  // `file` does not exist.
  virtual StatusOr<bool> PutFile(const std::string& sha256,
                                 const std::filesystem::path& file,
                                 bool move) = 0;

  // As PutFile with `move`, for a file whose SHA-256 the caller computed
  // while writing it (the bundle reader hashes each image as it spools it), so
  // the store need not read it again. The caller vouches for the hash.
  virtual StatusOr<bool> AdoptHashedFile(const std::string& sha256,
                                         const std::filesystem::path& file) {
    return PutFile(sha256, file, /*move=*/true);
  }

  // As PutFile, for bytes in memory.
  virtual StatusOr<bool> PutBytes(const std::string& sha256,
                                  std::string_view bytes) = 0;

  // The object's bytes; kNotFound when absent.
  virtual StatusOr<std::string> Get(const std::string& sha256) = 0;

  virtual StatusOr<bool> Contains(const std::string& sha256) = 0;

  // Deletes the object; kNotFound when absent. The caller makes sure that no
  // survey still refers to it.
  virtual Status Remove(const std::string& sha256) = 0;

  // Bytes of all objects (their contents, not the space the medium uses).
  virtual StatusOr<uint64_t> TotalBytes() = 0;

  // Calls `visit` for every object, in no set order; stops at the first
  // error `visit` returns and returns it. Objects put meanwhile may or may
  // not be visited.
  virtual Status ForEachObject(
      const std::function<Status(const StoredObject&)>& visit) = 0;

  // Removes what crashed writers left behind that is older than `min_age`
  // and returns how many pieces; a store whose puts are atomic (S3, SQLite)
  // leaves nothing.
  virtual StatusOr<int64_t> RemoveStaleTemporaries(Duration /*min_age*/) {
    return int64_t{0};
  }

  // A batch of puts (one survey's images): until EndBatch() objects are
  // published without flushing each to disk, and EndBatch() makes all of them
  // durable with one flush. Callers must not rely on a batched object
  // surviving a crash until EndBatch() returned ok (the ingest calls it before
  // it commits the survey that refers to them). Not nestable; a store without
  // a cheaper batch flush implements both as no-ops.
  virtual void BeginBatch() {}
  virtual Status EndBatch() { return Status::Ok(); }
};

// Objects as files, root/ab/cd/<sha256> (the first two pairs of hex digits
// fan the files out so that no directory holds millions of entries). A write
// goes to root/tmp/, is fsynced and renamed under its name, and the directory
// is fsynced: a crash leaves at worst a stray temporary file, never a partial
// object under its final name. Safe for concurrent use by threads and
// processes: two writers of the same object both rename identical bytes.
class FileFrameStore final : public FrameStore {
 public:
  // Directories are created when first needed.
  explicit FileFrameStore(std::filesystem::path root);

  StatusOr<bool> PutFile(const std::string& sha256,
                         const std::filesystem::path& file,
                         bool move) override;
  StatusOr<bool> AdoptHashedFile(const std::string& sha256,
                                 const std::filesystem::path& file) override;
  StatusOr<bool> PutBytes(const std::string& sha256,
                          std::string_view bytes) override;
  StatusOr<std::string> Get(const std::string& sha256) override;
  StatusOr<bool> Contains(const std::string& sha256) override;
  Status Remove(const std::string& sha256) override;
  StatusOr<uint64_t> TotalBytes() override;
  Status ForEachObject(
      const std::function<Status(const StoredObject&)>& visit) override;
  // Batched puts skip the two fsyncs per object; EndBatch() is one syncfs()
  // of the store's file system. An object torn by a crash inside a batch is
  // unreferenced, and a later put of the same key finds its size wrong and
  // replaces it. The batch flag belongs to this instance: do not share an
  // instance between a batching thread and others.
  void BeginBatch() override { batch_ = true; }
  Status EndBatch() override;

  // Deletes temporary files left by crashed writers that are older than
  // `min_age` (young ones may belong to a write in progress in another
  // process). Returns how many it deleted.
  StatusOr<int64_t> RemoveStaleTemporaries(Duration min_age) override;

  // Where the object with this key lives (whether or not it exists).
  // kInvalidArgument for a malformed key.
  StatusOr<std::filesystem::path> ObjectPath(const std::string& sha256) const;

  const std::filesystem::path& root() const { return root_; }

 private:
  StatusOr<bool> Put(const std::string& sha256,
                     const std::filesystem::path& file,
                     bool move,
                     bool hash_known);
  // Makes the directories of `object` and root/tmp exist.
  Status EnsureDirectories(const std::filesystem::path& object_dir);
  // Renames `temp` to `object` and syncs the directory; removes `temp` when
  // that fails.
  Status Publish(const std::filesystem::path& temp,
                 const std::filesystem::path& object);
  // A new temporary file name under root/tmp.
  std::filesystem::path TempPath() const;

  std::filesystem::path root_;
  bool batch_ = false;
  std::mutex known_dirs_mu_;
  std::unordered_set<std::string> known_dirs_;  // Guarded by known_dirs_mu_.
};

// Objects as rows of the `blobs` table (schema v1) of a Database. Writes join
// the caller's transaction when one is open, so frames can go in with the rest
// of a bundle, all or nothing; otherwise each write commits by itself. Holds a
// reference to `db`, which must outlive the store; not thread-safe, like the
// Database.
class SqliteBlobFrameStore final : public FrameStore {
 public:
  explicit SqliteBlobFrameStore(Database& db) : db_(db) {}

  // With `move`, the file is removed once its row is written, before the
  // caller's transaction (if any) commits.
  StatusOr<bool> PutFile(const std::string& sha256,
                         const std::filesystem::path& file,
                         bool move) override;
  StatusOr<bool> PutBytes(const std::string& sha256,
                          std::string_view bytes) override;
  StatusOr<std::string> Get(const std::string& sha256) override;
  StatusOr<bool> Contains(const std::string& sha256) override;
  Status Remove(const std::string& sha256) override;
  StatusOr<uint64_t> TotalBytes() override;
  // Rows have no time of writing: `written` is the epoch, and they share the
  // database's transactions, so nothing is ever half-ingested among them.
  Status ForEachObject(
      const std::function<Status(const StoredObject&)>& visit) override;

 private:
  Database& db_;
};

}  // namespace rfs::storage

#endif  // RFS_STORAGE_FRAME_STORE_H_
