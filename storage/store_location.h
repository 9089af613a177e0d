#ifndef RFS_STORAGE_STORE_LOCATION_H_
#define RFS_STORAGE_STORE_LOCATION_H_

#include <filesystem>
#include <memory>
#include <string>

#include "core/status.h"
#include "storage/database.h"
#include "storage/frame_store.h"

namespace rfs::storage {

// Where an installation keeps its metadata and its objects: what the
// commands' --data, --db, --objects, --s3-endpoint and --s3-region say.
//
//   --data DIR                  the embedded default: DIR/rfsurvey.db and
//                               DIR/frames/; always the local working
//                               directory (spool, uploads in progress)
//   --db sqlite:DIR             the SQLite database DIR/rfsurvey.db
//   --db postgresql://U@H:P/DB  a PostgreSQL database (it must exist)
//   --objects file:DIR          objects as files under DIR
//   --objects s3://BUCKET[/P]   objects in an S3 bucket under the prefix P,
//                               at --s3-endpoint, signed for --s3-region,
//                               with AWS_ACCESS_KEY_ID/AWS_SECRET_ACCESS_KEY
//
// A location with neither --db nor --objects is today's data directory.
struct StoreLocation {
  std::filesystem::path data;
  std::string db;
  std::string objects;
  std::string s3_endpoint;
  std::string s3_region = "us-east-1";

  // True when no flag named a store.
  bool empty() const { return data.empty() && db.empty() && objects.empty(); }

  // The embedded default at `dir`.
  static StoreLocation Directory(std::filesystem::path dir);

  // kInvalidArgument naming the flag: an unknown scheme, an s3:// store
  // without --s3-endpoint, no --data where a URL does not replace it.
  Status Validate() const;

  // True when the metadata is the SQLite database of a local directory.
  bool embedded_db() const;
  // True when the objects are files of a local directory.
  bool file_objects() const;

  // The database URL Database::OpenUrl takes (sqlite:PATH or
  // postgresql://...).
  std::string DatabaseUrl() const;
  // The directory of the SQLite database, or of the file objects; empty
  // when they are not local.
  std::filesystem::path DatabaseDir() const;
  std::filesystem::path ObjectsDir() const;

  // For logs and errors: both stores, with no password.
  std::string Describe() const;

  // A new connection to the database, migrated (errors of Database::OpenUrl).
  StatusOr<Database> OpenDatabase(const OpenOptions& options) const;
  // The object store; an S3 store checks its bucket and credentials with one
  // listing (kFailedPrecondition naming endpoint and bucket when refused).
  StatusOr<std::unique_ptr<FrameStore>> OpenObjects() const;
};

}  // namespace rfs::storage

#endif  // RFS_STORAGE_STORE_LOCATION_H_
