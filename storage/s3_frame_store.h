#ifndef RFS_STORAGE_S3_FRAME_STORE_H_
#define RFS_STORAGE_S3_FRAME_STORE_H_

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "core/status.h"
#include "core/time.h"
#include "storage/frame_store.h"
#include "storage/s3_client.h"

namespace rfs::storage {

struct S3FrameStoreOptions {
  S3ClientOptions s3;
  // Objects live under key_prefix/ab/cd/<sha256> in the bucket ("" puts them
  // at the bucket's root). Letters, digits, '.', '_', '-' and inner '/' only;
  // no leading or trailing '/'.
  std::string key_prefix;

  // kInvalidArgument naming the field and value.
  Status Validate() const;
};

// One object of the store, as a listing reports it.
struct S3StoredObject {
  std::string key;     // The object's key in the bucket.
  std::string sha256;  // Its name in the store; empty for a key that does not
                       // follow the store's layout (not the store's object).
  uint64_t size_bytes = 0;
  Time last_modified;
};

// The frame store in an S3-compatible bucket: the FrameStore contract with
// objects at key_prefix/ab/cd/<sha256>, like FileFrameStore's fan-out.
//
// Content addressing is kept: a put checks that the bytes hash to the key
// before sending them (kDataLoss otherwise; nothing is sent), so a retried
// or repeated put stores the same bytes under the same name and is harmless.
// A put first asks (HEAD) whether the object is there with the right size
// and written within kRefreshAfter, and then sends nothing; an object of
// another size is replaced, an older one sent again. Get checks
// the SHA-256 of what it read (kDataLoss when the stored bytes are not the
// key's). Remove is a HEAD (kNotFound when absent, since S3's DELETE answers
// 204 for a missing key too) and a DELETE. An object is durable when its put
// returns, so BeginBatch/EndBatch are no-ops: objects written before the
// metadata commit that refers to them are never missing after it.
//
// Errors are the S3Client's (s3_client.h); kNotFound for a missing object.
// Thread-safe: one instance may serve all threads.
class S3FrameStore final : public FrameStore {
 public:
  // A put of an object stored longer ago sends it again (see StoredObject).
  static constexpr Duration kRefreshAfter =
      Duration::FromMilliseconds(3600 * 1000);

  // Checks the options and then the bucket and credentials with one listing:
  // kFailedPrecondition (with the S3 error code, e.g. SignatureDoesNotMatch
  // or NoSuchBucket, the endpoint and bucket) when the store refuses it.
  static StatusOr<std::unique_ptr<S3FrameStore>> Open(
      S3FrameStoreOptions options);
  // As Open, without the check: the first call reports those errors.
  static StatusOr<std::unique_ptr<S3FrameStore>> Create(
      S3FrameStoreOptions options);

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
  // One listing of the whole prefix: a request per 1000 objects.
  StatusOr<uint64_t> TotalBytes() override;
  Status ForEachObject(
      const std::function<Status(const StoredObject&)>& visit) override;

  // Calls `visit` for every object under key_prefix/`store_prefix` in key
  // order ("" lists the whole store, "ab/" one fan-out folder), with its
  // size and time of last modification. Stops at the first error `visit`
  // returns and returns it.
  Status List(std::string_view store_prefix,
              const std::function<Status(const S3StoredObject&)>& visit);

  // The object's key in the bucket; kInvalidArgument for a malformed key.
  StatusOr<std::string> ObjectKey(const std::string& sha256) const;

  S3Client& client() { return *client_; }

 private:
  S3FrameStore(std::unique_ptr<S3Client> client, std::string key_prefix);

  // Puts a file whose bytes are known to hash to `sha256`.
  StatusOr<bool> PutVerifiedFile(const std::string& sha256,
                                 const std::filesystem::path& file,
                                 bool move);
  // True when the object is stored with `size_bytes` bytes.
  StatusOr<bool> HasObject(const std::string& key, uint64_t size_bytes);
  // The sha256 a bucket key names, or "" when it is not one of ours.
  std::string Sha256OfKey(std::string_view key) const;

  std::unique_ptr<S3Client> client_;
  std::string prefix_;  // key_prefix plus "/", or "".
};

}  // namespace rfs::storage

#endif  // RFS_STORAGE_S3_FRAME_STORE_H_
