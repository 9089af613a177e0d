#ifndef RFS_STORAGE_S3_CLIENT_H_
#define RFS_STORAGE_S3_CLIENT_H_

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "core/time.h"

namespace rfs::storage {

struct S3Credentials {
  std::string access_key_id;  // May contain a colon (Swift's "test:tester").
  std::string secret_access_key;
};

// The credentials in AWS_ACCESS_KEY_ID and AWS_SECRET_ACCESS_KEY, the
// variables every S3 tool reads. kFailedPrecondition naming the variable when
// either is unset or empty.
StatusOr<S3Credentials> S3CredentialsFromEnvironment();

// When and how often a failed request is sent again. Only failures that may
// pass are retried: HTTP 5xx, 429 and SlowDown, and transport errors
// (connection refused or reset, timeouts); never another 4xx.
struct S3RetryPolicy {
  // Attempts per request, the first one included; 1 turns retries off.
  // Raising it rides out longer outages at the cost of a later failure.
  int max_attempts = 6;
  // The wait before the second attempt; each later wait is
  // `backoff_multiplier` times the one before, up to `max_backoff_s`. Each
  // wait is drawn uniformly from [w/2, w] so that clients that failed
  // together do not come back together.
  double initial_backoff_s = 0.1;
  double backoff_multiplier = 2;
  double max_backoff_s = 5;
  // Seeds the jitter: the same seed gives the same sequence of waits.
  uint64_t seed = 1;
};

// The wait in seconds before attempt `attempt` (2 for the first retry, 3,
// ...) under `policy`, its jitter drawn from `rng`. S3Client draws from one
// generator seeded with policy.seed.
double RetryWaitS(const S3RetryPolicy& policy,
                  int attempt,
                  std::mt19937_64& rng);

struct S3ClientOptions {
  // Scheme, host and optional port, no path: "http://127.0.0.1:8080",
  // "https://s3.eu-west-1.amazonaws.com". Requests are path-style
  // (endpoint/bucket/key), which every S3-compatible server accepts.
  std::string endpoint_url;
  std::string region = "us-east-1";  // Signed into every request (SigV4).
  std::string bucket;
  S3Credentials credentials;
  // Time to establish a TCP (and TLS) connection before the attempt fails.
  double connect_timeout_s = 10;
  // An attempt whose transfer stays below low_speed_limit_bytes_per_s for
  // low_speed_time_s fails (and is retried): a stalled connection is caught
  // without bounding the total time of a large object. Lowering the time
  // detects stalls sooner but fails slow links.
  int64_t low_speed_limit_bytes_per_s = 1024;
  double low_speed_time_s = 30;
  S3RetryPolicy retry;
  // Files larger than multipart_threshold_bytes are uploaded in parts of
  // part_size_bytes (S3 requires at least 5 MiB for every part but the last,
  // and allows 10000 parts). Larger parts mean fewer requests but more bytes
  // sent again when a part fails.
  uint64_t part_size_bytes = uint64_t{8} << 20;
  uint64_t multipart_threshold_bytes = uint64_t{8} << 20;
  // Keys per ListObjectsV2 page (S3's maximum is 1000).
  int list_max_keys = 1000;

  // kInvalidArgument naming the field and value.
  Status Validate() const;
};

// An object as a listing or HEAD reports it.
struct S3ObjectInfo {
  std::string key;
  uint64_t size_bytes = 0;
  Time last_modified;
  // As the server gives it, quotes included. Not an MD5 for a multipart
  // upload: S3 writes "<md5 of the parts' md5s>-<parts>".
  std::string etag;
};

// A client for one bucket of an S3-compatible object store, over libcurl
// with its SigV4 signing. Every request carries x-amz-content-sha256 with the
// payload's SHA-256, so the server verifies the bytes as well as the
// signature. Failures are retried per options.retry and then mapped to a
// Status (the table in docs/storage.md):
//   403 (SignatureDoesNotMatch, AccessDenied, InvalidAccessKeyId, ...),
//   NoSuchBucket, other 409/412             -> kFailedPrecondition
//   404 for a key, NoSuchUpload             -> kNotFound
//   BadDigest, XAmzContentSHA256Mismatch, IncompleteBody -> kDataLoss
//   413, EntityTooLarge                     -> kResourceExhausted
//   5xx, 429 and transport errors once the retries are spent -> kIoError,
//     message starting "object store unavailable" (transient: the job
//     runner retries kIoError)
//   other 4xx, malformed XML answers        -> kInternal (a bug here)
// Messages hold the method, the S3 error Code and Message and the attempts;
// the context is endpoint/bucket/key.
//
// Thread-safe: each call takes a curl easy handle from a pool (creating one
// when all are busy) and returns it afterwards, so concurrent calls run in
// parallel and later calls reuse the handles' connections.
class S3Client {
 public:
  // kInvalidArgument for bad options. No request is made.
  static StatusOr<std::unique_ptr<S3Client>> Create(S3ClientOptions options);
  ~S3Client();
  S3Client(const S3Client&) = delete;
  S3Client& operator=(const S3Client&) = delete;

  // Creates the bucket; kAlreadyExists when this account owns it already.
  Status CreateBucket();
  // Checks that the bucket exists and the credentials are accepted, with a
  // one-key listing (HEAD answers carry no error code to report).
  Status CheckBucket();

  // Uploads `bytes` under `key` in one request, replacing any object there.
  Status PutObject(const std::string& key, std::string_view bytes);
  // Uploads the file under `key`, streamed from disk: in one request up to
  // multipart_threshold_bytes, otherwise as a multipart upload of
  // part_size_bytes parts, which is aborted (its parts deleted) when a part
  // or the completion fails. Memory use does not grow with the file.
  // kNotFound when the file does not exist; kIoError when it cannot be read.
  // A caller that knows the file's SHA-256 (64 lower-case hex digits) passes
  // it, so that a single-request upload does not read the file twice.
  Status PutObjectFromFile(const std::string& key,
                           const std::filesystem::path& file,
                           const std::string& sha256_hex = {});
  // The object's bytes; kNotFound when absent.
  StatusOr<std::string> GetObject(const std::string& key);
  // Size and time of the object; nullopt when absent (a 404 to HEAD, which
  // is also what a missing bucket answers). When the HEAD is refused, a
  // one-byte GET fetches the error's S3 code, which HEAD answers lack.
  StatusOr<std::optional<S3ObjectInfo>> HeadObject(const std::string& key);
  // Deletes the object. Ok when it was absent too: S3 answers 204 either way.
  Status DeleteObject(const std::string& key);
  // Calls `visit` for every object whose key starts with `prefix`, in key
  // order, one ListObjectsV2 page of list_max_keys at a time (following
  // continuation tokens). Stops at the first error `visit` returns and
  // returns it.
  Status ListObjects(const std::string& prefix,
                     const std::function<Status(const S3ObjectInfo&)>& visit);

  const S3ClientOptions& options() const { return options_; }
  // HTTP requests sent so far, retries included (for tests and metrics).
  uint64_t requests_sent() const { return requests_sent_.load(); }

 private:
  struct Request;
  struct Response;
  struct Attempted;

  explicit S3Client(S3ClientOptions options);

  // Sends `request`, retrying per the policy; any answer outside
  // `ok_statuses` becomes the mapped error.
  StatusOr<Response> Send(const Request& request,
                          std::initializer_list<long> ok_statuses);
  // One attempt on a pooled handle.
  Attempted Attempt(const Request& request);
  // The next jittered wait before attempt `attempt` (2, 3, ...).
  Duration Backoff(int attempt);
  // endpoint/bucket/key?query, the query in canonical form.
  std::string Url(const Request& request) const;
  // Signing, credentials and timeouts on a CURL handle.
  void SetConnectionOptions(void* curl) const;

  Status PutMultipart(const std::string& key, int fd, uint64_t size_bytes);
  StatusOr<std::string> UploadPart(const std::string& key,
                                   const std::string& upload_id,
                                   int part_number,
                                   int fd,
                                   uint64_t offset,
                                   uint64_t length);
  Status CompleteMultipart(const std::string& key,
                           const std::string& upload_id,
                           const std::vector<std::string>& etags);

  void* TakeHandle();
  void ReturnHandle(void* handle);

  const S3ClientOptions options_;
  const std::string sigv4_;  // "aws:amz:REGION:s3"

  std::mutex mu_;
  std::vector<void*> idle_handles_;  // CURL*; guarded by mu_.
  std::mt19937_64 jitter_;           // Guarded by mu_.
  std::atomic<uint64_t> requests_sent_{0};
};

}  // namespace rfs::storage

#endif  // RFS_STORAGE_S3_CLIENT_H_
