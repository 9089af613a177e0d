#include "storage/s3_frame_store.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

#include "storage/sha256.h"

namespace rfs::storage {
namespace {

namespace fs = std::filesystem;

Status RefuseMalformedKey(const std::string& sha256) {
  if (IsSha256Hex(sha256)) return Status::Ok();
  return InvalidArgumentError(
      "S3 frame store key must be a SHA-256 in 64 lower-case hex digits, "
      "not '" +
      sha256.substr(0, 80) + "'");
}

Status NotItsKey(const std::string& sha256,
                 const std::string& actual,
                 const std::string& where) {
  return DataLossError(
      "bytes hash to " + actual + ", not to their key " + sha256 + "; refused",
      where);
}

// The size of a regular file; kNotFound when it does not exist.
StatusOr<uint64_t> RegularFileSize(const fs::path& file) {
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0) {
    if (errno == ENOENT) return NotFoundError("no such file", file.string());
    return IoError(std::string("stat: ") + std::strerror(errno), file.string());
  }
  if (!S_ISREG(st.st_mode))
    return InvalidArgumentError("not a regular file", file.string());
  return static_cast<uint64_t>(st.st_size);
}

Status RemoveMovedFile(const fs::path& file) {
  if (::unlink(file.c_str()) == 0 || errno == ENOENT) return Status::Ok();
  return IoError(std::string("remove the moved file: ") + std::strerror(errno),
                 file.string());
}

}  // namespace

Status S3FrameStoreOptions::Validate() const {
  RFS_RETURN_IF_ERROR(s3.Validate());
  const bool bad_chars =
      key_prefix.find_first_not_of(
          "abcdefghijklmnopqrstuvwxyz"
          "ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-/") != std::string::npos;
  if (bad_chars || key_prefix.starts_with('/') || key_prefix.ends_with('/') ||
      key_prefix.find("//") != std::string::npos)
    return InvalidArgumentError(
        "S3 option key_prefix = '" + key_prefix +
        "': letters, digits, '.', '_', '-' and inner single '/' only");
  return Status::Ok();
}

StatusOr<std::unique_ptr<S3FrameStore>> S3FrameStore::Create(
    S3FrameStoreOptions options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  RFS_ASSIGN_OR_RETURN(std::unique_ptr<S3Client> client,
                       S3Client::Create(std::move(options.s3)));
  return std::unique_ptr<S3FrameStore>(
      new S3FrameStore(std::move(client), options.key_prefix));
}

StatusOr<std::unique_ptr<S3FrameStore>> S3FrameStore::Open(
    S3FrameStoreOptions options) {
  RFS_ASSIGN_OR_RETURN(std::unique_ptr<S3FrameStore> store,
                       Create(std::move(options)));
  RFS_RETURN_IF_ERROR(store->client_->CheckBucket());
  return store;
}

S3FrameStore::S3FrameStore(std::unique_ptr<S3Client> client,
                           std::string key_prefix)
    : client_(std::move(client)),
      prefix_(key_prefix.empty() ? "" : std::move(key_prefix) + "/") {}

StatusOr<std::string> S3FrameStore::ObjectKey(const std::string& sha256) const {
  RFS_RETURN_IF_ERROR(RefuseMalformedKey(sha256));
  return prefix_ + sha256.substr(0, 2) + "/" + sha256.substr(2, 2) + "/" +
         sha256;
}

std::string S3FrameStore::Sha256OfKey(std::string_view key) const {
  if (!key.starts_with(prefix_)) return "";
  key.remove_prefix(prefix_.size());
  // "ab/cd/" and the 64 digits that start with "abcd".
  if (key.size() != 70 || key[2] != '/' || key[5] != '/') return "";
  const std::string sha256(key.substr(6));
  if (!IsSha256Hex(sha256) || key.substr(0, 2) != sha256.substr(0, 2) ||
      key.substr(3, 2) != sha256.substr(2, 2))
    return "";
  return sha256;
}

StatusOr<bool> S3FrameStore::HasObject(const std::string& key,
                                       uint64_t size_bytes) {
  RFS_ASSIGN_OR_RETURN(const std::optional<S3ObjectInfo> head,
                       client_->HeadObject(key));
  // An object of another size was written by someone else under our name
  // (the store's own puts are atomic) and is replaced. One that has not been
  // written for kRefreshAfter is sent again, so that its time tells the
  // garbage collector that an ingest wants it (S3 has no cheap "touch").
  return head.has_value() && head->size_bytes == size_bytes &&
         Now() - head->last_modified < kRefreshAfter;
}

StatusOr<bool> S3FrameStore::PutBytes(const std::string& sha256,
                                      std::string_view bytes) {
  RFS_ASSIGN_OR_RETURN(const std::string key, ObjectKey(sha256));
  const std::string actual = Sha256Hex(bytes);
  if (actual != sha256) return NotItsKey(sha256, actual, "PutBytes");
  RFS_ASSIGN_OR_RETURN(const bool present, HasObject(key, bytes.size()));
  if (present) return false;
  RFS_RETURN_IF_ERROR(client_->PutObject(key, bytes));
  return true;
}

StatusOr<bool> S3FrameStore::PutFile(const std::string& sha256,
                                     const fs::path& file,
                                     bool move) {
  RFS_RETURN_IF_ERROR(RefuseMalformedKey(sha256));
  RFS_RETURN_IF_ERROR(RegularFileSize(file));
  RFS_ASSIGN_OR_RETURN(const std::string actual, Sha256OfFile(file));
  if (actual != sha256) return NotItsKey(sha256, actual, file.string());
  return PutVerifiedFile(sha256, file, move);
}

StatusOr<bool> S3FrameStore::AdoptHashedFile(const std::string& sha256,
                                             const fs::path& file) {
  RFS_RETURN_IF_ERROR(RefuseMalformedKey(sha256));
  return PutVerifiedFile(sha256, file, /*move=*/true);
}

StatusOr<bool> S3FrameStore::PutVerifiedFile(const std::string& sha256,
                                             const fs::path& file,
                                             bool move) {
  RFS_ASSIGN_OR_RETURN(const std::string key, ObjectKey(sha256));
  RFS_ASSIGN_OR_RETURN(const uint64_t size, RegularFileSize(file));
  RFS_ASSIGN_OR_RETURN(const bool present, HasObject(key, size));
  if (!present)
    RFS_RETURN_IF_ERROR(client_->PutObjectFromFile(key, file, sha256));
  if (move) RFS_RETURN_IF_ERROR(RemoveMovedFile(file));
  return !present;
}

StatusOr<std::string> S3FrameStore::Get(const std::string& sha256) {
  RFS_ASSIGN_OR_RETURN(const std::string key, ObjectKey(sha256));
  auto bytes = client_->GetObject(key);
  if (!bytes.ok()) {
    if (bytes.status().code() != StatusCode::kNotFound) return bytes.status();
    return NotFoundError("no frame object " + sha256, bytes.status().context());
  }
  const std::string actual = Sha256Hex(*bytes);
  if (actual != sha256)
    return DataLossError("stored object " + key + " hashes to " + actual +
                         ", not to its key: it is corrupt");
  return bytes;
}

StatusOr<bool> S3FrameStore::Contains(const std::string& sha256) {
  RFS_ASSIGN_OR_RETURN(const std::string key, ObjectKey(sha256));
  RFS_ASSIGN_OR_RETURN(const std::optional<S3ObjectInfo> head,
                       client_->HeadObject(key));
  return head.has_value();
}

Status S3FrameStore::Remove(const std::string& sha256) {
  RFS_ASSIGN_OR_RETURN(const std::string key, ObjectKey(sha256));
  RFS_ASSIGN_OR_RETURN(const bool present, Contains(sha256));
  if (!present)
    return NotFoundError("no frame object " + sha256,
                         client_->options().endpoint_url + "/" +
                             client_->options().bucket + "/" + key);
  return client_->DeleteObject(key);
}

Status S3FrameStore::List(
    std::string_view store_prefix,
    const std::function<Status(const S3StoredObject&)>& visit) {
  return client_->ListObjects(
      prefix_ + std::string(store_prefix), [&](const S3ObjectInfo& object) {
        return visit(S3StoredObject{.key = object.key,
                                    .sha256 = Sha256OfKey(object.key),
                                    .size_bytes = object.size_bytes,
                                    .last_modified = object.last_modified});
      });
}

StatusOr<uint64_t> S3FrameStore::TotalBytes() {
  uint64_t total = 0;
  RFS_RETURN_IF_ERROR(ForEachObject([&](const StoredObject& object) {
    total += object.size_bytes;
    return Status::Ok();
  }));
  return total;
}

Status S3FrameStore::ForEachObject(
    const std::function<Status(const StoredObject&)>& visit) {
  return List("", [&](const S3StoredObject& object) {
    if (object.sha256.empty()) return Status::Ok();
    return visit(StoredObject{.sha256 = object.sha256,
                              .size_bytes = object.size_bytes,
                              .written = object.last_modified});
  });
}

}  // namespace rfs::storage
