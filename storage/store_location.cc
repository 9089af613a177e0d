#include "storage/store_location.h"

#include <string_view>
#include <utility>

#include "storage/data_dir.h"
#include "storage/s3_frame_store.h"

namespace rfs::storage {
namespace {

namespace fs = std::filesystem;

bool IsPostgresUrl(std::string_view url) {
  return url.starts_with("postgresql://") || url.starts_with("postgres://");
}

// The URL without its user and password: they may hold a secret.
std::string WithoutCredentials(std::string_view url) {
  const size_t scheme_end = url.find("//");
  const size_t at = url.rfind('@');
  if (scheme_end == std::string_view::npos || at == std::string_view::npos)
    return std::string(url);
  return std::string(url.substr(0, scheme_end + 2)) +
         std::string(url.substr(at + 1));
}

// s3://BUCKET/PREFIX split in two; the prefix loses its trailing '/'.
std::pair<std::string, std::string> SplitS3Url(std::string_view url) {
  url.remove_prefix(5);
  const size_t slash = url.find('/');
  if (slash == std::string_view::npos) return {std::string(url), ""};
  std::string prefix(url.substr(slash + 1));
  while (prefix.ends_with('/')) prefix.pop_back();
  return {std::string(url.substr(0, slash)), prefix};
}

}  // namespace

StoreLocation StoreLocation::Directory(fs::path dir) {
  StoreLocation location;
  location.data = std::move(dir);
  return location;
}

Status StoreLocation::Validate() const {
  if (!db.empty() && !db.starts_with("sqlite:") && !IsPostgresUrl(db)) {
    return InvalidArgumentError(
        "--db is sqlite:DIR or postgresql://USER@HOST:PORT/DB, got '" +
            WithoutCredentials(db) + "'",
        "--db");
  }
  if (db == "sqlite:")
    return InvalidArgumentError("--db sqlite: needs a directory", "--db");
  if (!objects.empty() && !objects.starts_with("file:") &&
      !objects.starts_with("s3://")) {
    return InvalidArgumentError(
        "--objects is file:DIR or s3://BUCKET/PREFIX, got '" + objects + "'",
        "--objects");
  }
  if (objects == "file:")
    return InvalidArgumentError("--objects file: needs a directory",
                                "--objects");
  if (objects.starts_with("s3://")) {
    if (SplitS3Url(objects).first.empty())
      return InvalidArgumentError("--objects s3:// needs a bucket",
                                  "--objects");
    if (s3_endpoint.empty())
      return InvalidArgumentError(
          "--objects " + objects + " needs --s3-endpoint URL", "--s3-endpoint");
  }
  if (data.empty()) {
    // The working directory holds the spool and uploads in progress; only a
    // location whose both stores are named elsewhere can do without it, and
    // then only commands that need no spool (they say so).
    if (db.empty() || objects.empty())
      return InvalidArgumentError(
          "no data directory: give --data DIR (or both --db and --objects)",
          "--data");
  }
  return Status::Ok();
}

bool StoreLocation::embedded_db() const { return !IsPostgresUrl(db); }

bool StoreLocation::file_objects() const {
  return !objects.starts_with("s3://");
}

fs::path StoreLocation::DatabaseDir() const {
  if (db.starts_with("sqlite:")) return fs::path(db.substr(7));
  return embedded_db() ? data : fs::path();
}

fs::path StoreLocation::ObjectsDir() const {
  if (objects.starts_with("file:")) return fs::path(objects.substr(5));
  return file_objects() ? data / "frames" : fs::path();
}

std::string StoreLocation::DatabaseUrl() const {
  if (!embedded_db()) return db;
  return "sqlite:" + (DatabaseDir() / DataDir::kDatabaseName).string();
}

std::string StoreLocation::Describe() const {
  const std::string objects_where = file_objects()
                                        ? "file:" + ObjectsDir().string()
                                        : objects + " at " + s3_endpoint;
  return "database " + WithoutCredentials(DatabaseUrl()) + ", objects " +
         objects_where;
}

StatusOr<Database> StoreLocation::OpenDatabase(
    const OpenOptions& options) const {
  RFS_RETURN_IF_ERROR(Validate());
  return Database::OpenUrl(DatabaseUrl(), options);
}

StatusOr<std::unique_ptr<FrameStore>> StoreLocation::OpenObjects() const {
  RFS_RETURN_IF_ERROR(Validate());
  if (file_objects()) return std::make_unique<FileFrameStore>(ObjectsDir());
  S3FrameStoreOptions options;
  std::tie(options.s3.bucket, options.key_prefix) = SplitS3Url(objects);
  options.s3.endpoint_url = s3_endpoint;
  options.s3.region = s3_region;
  RFS_ASSIGN_OR_RETURN(options.s3.credentials, S3CredentialsFromEnvironment());
  RFS_ASSIGN_OR_RETURN(std::unique_ptr<S3FrameStore> store,
                       S3FrameStore::Open(std::move(options)));
  return std::unique_ptr<FrameStore>(std::move(store));
}

}  // namespace rfs::storage
