#include "storage/data_dir.h"

#include <stdlib.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <system_error>
#include <utility>

namespace rfs::storage {
namespace {

namespace fs = std::filesystem;

Status MakeDirectories(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec)
    return IoError("cannot create directory: " + ec.message(), dir.string());
  return Status::Ok();
}

// Without `create`, a SQLite database that is not there is the caller's
// mistake (a wrong --data), not a database to make.
Status CheckEmbeddedDatabaseExists(const fs::path& dir) {
  const fs::path db_path = dir / DataDir::kDatabaseName;
  std::error_code ec;
  const bool exists = fs::exists(db_path, ec);
  if (ec) return IoError("cannot stat: " + ec.message(), db_path.string());
  if (!exists) {
    return NotFoundError("not an rfsurvey data directory: " +
                             std::string(DataDir::kDatabaseName) +
                             " is missing (ingest a bundle to create one)",
                         dir.string());
  }
  return Status::Ok();
}

StatusOr<fs::path> MakeTemporaryDirectory() {
  std::error_code ec;
  const fs::path base = fs::temp_directory_path(ec);
  if (ec) return IoError("no temporary directory: " + ec.message());
  std::string name = (base / "rfsurvey-spool-XXXXXX").string();
  if (::mkdtemp(name.data()) == nullptr)
    return IoError(std::string("cannot create: ") + std::strerror(errno), name);
  return fs::path(name);
}

}  // namespace

DataDir::TemporarySpool::~TemporarySpool() {
  std::error_code ignored;
  fs::remove_all(dir, ignored);
}

StatusOr<DataDir> DataDir::Open(const fs::path& root,
                                bool create,
                                const OpenOptions& options) {
  if (root.empty()) return InvalidArgumentError("no data directory given");
  return Open(StoreLocation::Directory(root), create, options);
}

StatusOr<DataDir> DataDir::Open(const StoreLocation& location,
                                bool create,
                                const OpenOptions& options) {
  RFS_RETURN_IF_ERROR(location.Validate());
  if (location.embedded_db()) {
    if (create) {
      RFS_RETURN_IF_ERROR(MakeDirectories(location.DatabaseDir()));
    } else {
      RFS_RETURN_IF_ERROR(CheckEmbeddedDatabaseExists(location.DatabaseDir()));
    }
  }
  DataDir dir;
  dir.location_ = location;
  if (location.data.empty()) {
    RFS_ASSIGN_OR_RETURN(dir.spool_dir_, MakeTemporaryDirectory());
    dir.temporary_spool_ = std::make_unique<TemporarySpool>();
    dir.temporary_spool_->dir = dir.spool_dir_;
  } else {
    dir.spool_dir_ = location.data / "spool";
    RFS_RETURN_IF_ERROR(MakeDirectories(dir.spool_dir_));
  }
  if (location.file_objects())
    RFS_RETURN_IF_ERROR(MakeDirectories(location.ObjectsDir()));
  OpenOptions db_options = options;
  db_options.create_if_missing = create;
  RFS_ASSIGN_OR_RETURN(Database db, location.OpenDatabase(db_options));
  dir.db_ = std::make_unique<Database>(std::move(db));
  RFS_ASSIGN_OR_RETURN(dir.frames_, location.OpenObjects());
  return dir;
}

}  // namespace rfs::storage
