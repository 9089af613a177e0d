#ifndef RFS_STORAGE_DATA_DIR_H_
#define RFS_STORAGE_DATA_DIR_H_

#include <filesystem>
#include <memory>

#include "core/status.h"
#include "storage/database.h"
#include "storage/frame_store.h"
#include "storage/store_location.h"

namespace rfs::storage {

// One connection to an rfsurvey installation's stores (store_location.h).
// Its embedded default is one directory:
//   <root>/rfsurvey.db   the SQLite database (with its -wal and -shm files)
//   <root>/frames/       the FileFrameStore (docs/storage.md says why files)
//   <root>/spool/        where the ingest spools images while it checks them;
//                        on the frame store's file system, so that handing a
//                        checked image over is a rename
// With --db postgresql://... and --objects s3://... the root still holds the
// spool; a location without one spools to a temporary directory that goes
// with the DataDir.
// Move-only; db() and frames() stay valid across moves. Not thread-safe, like
// its Database: open one DataDir per thread.
class DataDir {
 public:
  static constexpr const char* kDatabaseName = "rfsurvey.db";

  // Opens the data directory at `root`. With `create`, a missing directory
  // and database are created (the parent of `root` must exist or be
  // creatable); without it, a directory without a database is kNotFound.
  // frames/ and spool/ are created when missing in both cases. Errors of
  // Database::Open otherwise (kDataLoss, kFailedPrecondition for a newer
  // schema, kIoError).
  static StatusOr<DataDir> Open(const std::filesystem::path& root,
                                bool create,
                                const OpenOptions& options = {});
  // As above for any location: `create` makes the local directories and the
  // SQLite database; a PostgreSQL database must exist (its schema is made or
  // migrated as Database::OpenUrl does). Errors of StoreLocation::Validate,
  // Database::OpenUrl and StoreLocation::OpenObjects.
  static StatusOr<DataDir> Open(const StoreLocation& location,
                                bool create,
                                const OpenOptions& options = {});

  DataDir(DataDir&&) noexcept = default;
  DataDir& operator=(DataDir&&) noexcept = default;

  Database& db() { return *db_; }
  FrameStore& frames() { return *frames_; }
  // The local working directory (empty when the location names none).
  const std::filesystem::path& root() const { return location_.data; }
  const std::filesystem::path& spool_dir() const { return spool_dir_; }
  const StoreLocation& location() const { return location_; }

 private:
  DataDir() = default;

  StoreLocation location_;
  std::filesystem::path spool_dir_;
  // A spool of the DataDir's own, removed with it.
  struct TemporarySpool {
    std::filesystem::path dir;
    ~TemporarySpool();
  };
  std::unique_ptr<TemporarySpool> temporary_spool_;
  std::unique_ptr<Database> db_;
  std::unique_ptr<FrameStore> frames_;
};

}  // namespace rfs::storage

#endif  // RFS_STORAGE_DATA_DIR_H_
