#include "storage/s3_client.h"

#include <curl/curl.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <thread>
#include <utility>

#include "storage/internal/s3_xml.h"
#include "storage/sha256.h"
#include "storage/store_metrics.h"

namespace rfs::storage {
namespace {

namespace fs = std::filesystem;

constexpr uint64_t kMinPartBytes = uint64_t{5} << 20;
constexpr uint64_t kMaxPartBytes = uint64_t{5} << 30;
constexpr uint64_t kMaxParts = 10'000;
constexpr size_t kHashChunkBytes = 1 << 20;

// S3's URI encoding (SigV4): unreserved characters stay, every other byte is
// %XX with upper-case hex; '/' stays in paths only. curl 7.88 signs the
// query as written, so it must be written in this canonical form (and in
// name order).
std::string UriEncode(std::string_view text, bool keep_slash) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~' ||
        (keep_slash && c == '/')) {
      out += ch;
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

Status FileError(int err, std::string_view what, const fs::path& path) {
  std::string message = std::string(what) + ": " + std::strerror(err);
  if (err == ENOENT) return NotFoundError(std::move(message), path.string());
  return IoError(std::move(message), path.string());
}

// SHA-256 of `length` bytes of `fd` from `offset`, read with pread so that
// the descriptor's position does not matter.
StatusOr<std::string> HashFileRange(int fd, uint64_t offset, uint64_t length) {
  Sha256 hash;
  std::string buffer(std::min<uint64_t>(length, kHashChunkBytes), '\0');
  for (uint64_t done = 0; done < length;) {
    const size_t want = std::min<uint64_t>(buffer.size(), length - done);
    const ssize_t n =
        ::pread(fd, buffer.data(), want, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return IoError(std::string("read: ") + std::strerror(errno));
    if (n == 0) return IoError("file shrank while it was uploaded");
    hash.Update(buffer.data(), static_cast<size_t>(n));
    done += static_cast<uint64_t>(n);
  }
  return hash.FinalHex();
}

// An open file, closed on destruction.
class ReadOnlyFile {
 public:
  explicit ReadOnlyFile(const fs::path& path)
      : fd_(::open(path.c_str(), O_RDONLY | O_CLOEXEC)) {}
  ~ReadOnlyFile() {
    if (fd_ >= 0) ::close(fd_);
  }
  ReadOnlyFile(const ReadOnlyFile&) = delete;
  ReadOnlyFile& operator=(const ReadOnlyFile&) = delete;
  int fd() const { return fd_; }

 private:
  int fd_;
};

bool IsRetryableHttp(long status, const std::string& s3_code) {
  return status >= 500 || status == 429 || s3_code == "SlowDown" ||
         s3_code == "RequestTimeout" || s3_code == "InternalError" ||
         s3_code == "ServiceUnavailable";
}

bool IsRetryableCurl(CURLcode code) {
  switch (code) {
    case CURLE_COULDNT_RESOLVE_HOST:
    case CURLE_COULDNT_CONNECT:
    case CURLE_OPERATION_TIMEDOUT:
    case CURLE_SEND_ERROR:
    case CURLE_RECV_ERROR:
    case CURLE_GOT_NOTHING:
    case CURLE_PARTIAL_FILE:
    case CURLE_HTTP2:
    case CURLE_HTTP2_STREAM:
    case CURLE_SSL_CONNECT_ERROR:
      return true;
    default:
      return false;
  }
}

// The table in s3_client.h and docs/storage.md.
StatusCode StatusCodeForS3(long status, const std::string& s3_code) {
  if (IsRetryableHttp(status, s3_code)) return StatusCode::kIoError;
  if (s3_code == "NoSuchBucket" || status == 403)
    return StatusCode::kFailedPrecondition;
  if (status == 404) return StatusCode::kNotFound;
  if (s3_code == "BadDigest" || s3_code == "XAmzContentSHA256Mismatch" ||
      s3_code == "IncompleteBody" || s3_code == "InvalidDigest")
    return StatusCode::kDataLoss;
  if (status == 413 || s3_code == "EntityTooLarge")
    return StatusCode::kResourceExhausted;
  if (s3_code == "BucketAlreadyOwnedByYou" || s3_code == "BucketAlreadyExists")
    return StatusCode::kAlreadyExists;
  if (status == 409 || status == 412) return StatusCode::kFailedPrecondition;
  return StatusCode::kInternal;
}

StatusCode StatusCodeForCurl(CURLcode code) {
  if (IsRetryableCurl(code)) return StatusCode::kIoError;
  switch (code) {
    case CURLE_URL_MALFORMAT:
    case CURLE_UNSUPPORTED_PROTOCOL:
      return StatusCode::kInvalidArgument;
    case CURLE_PEER_FAILED_VERIFICATION:
    case CURLE_SSL_CACERT_BADFILE:
    case CURLE_SSL_CERTPROBLEM:
    case CURLE_LOGIN_DENIED:
      return StatusCode::kFailedPrecondition;
    default:
      return StatusCode::kIoError;
  }
}

std::string Attempts(int attempts) {
  return " (" + std::to_string(attempts) +
         (attempts == 1 ? " attempt)" : " attempts)");
}

void InitCurlOnce() {
  static const CURLcode init = curl_global_init(CURL_GLOBAL_DEFAULT);
  (void)init;
}

}  // namespace

// ---------------------------------------------------------------------------
// Options

StatusOr<S3Credentials> S3CredentialsFromEnvironment() {
  S3Credentials credentials;
  for (auto [name, field] :
       {std::pair{"AWS_ACCESS_KEY_ID", &credentials.access_key_id},
        std::pair{"AWS_SECRET_ACCESS_KEY", &credentials.secret_access_key}}) {
    const char* value = std::getenv(name);
    if (value == nullptr || *value == '\0')
      return FailedPreconditionError(
          std::string(name) + " is not set: the S3 object store needs it");
    *field = value;
  }
  return credentials;
}

Status S3ClientOptions::Validate() const {
  const auto bad = [](std::string_view field,
                      const std::string& value,
                      std::string_view why) {
    return InvalidArgumentError("S3 option " + std::string(field) + " = '" +
                                value + "': " + std::string(why));
  };
  const size_t scheme_end = endpoint_url.find("://");
  const std::string scheme = endpoint_url.substr(0, scheme_end);
  if (scheme_end == std::string::npos ||
      (scheme != "http" && scheme != "https"))
    return bad(
        "endpoint_url", endpoint_url, "must start with http:// or https://");
  const std::string host = endpoint_url.substr(scheme_end + 3);
  if (host.empty() || host.find_first_of("/?#") != std::string::npos)
    return bad("endpoint_url",
               endpoint_url,
               "must be scheme://host[:port] without a path");
  if (region.empty() ||
      region.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789-") !=
          std::string::npos)
    return bad("region", region, "must be lower-case letters, digits and '-'");
  if (bucket.size() < 3 || bucket.size() > 63 ||
      bucket.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789.-") !=
          std::string::npos)
    return bad("bucket",
               bucket,
               "must be 3-63 lower-case letters, digits, '.' or '-'");
  if (credentials.access_key_id.empty() ||
      credentials.secret_access_key.empty())
    return InvalidArgumentError("S3 credentials are empty");
  if (!(connect_timeout_s > 0) || !(low_speed_time_s >= 1) ||
      low_speed_limit_bytes_per_s < 1)
    return InvalidArgumentError(
        "S3 timeouts must be positive (connect_timeout_s > 0, "
        "low_speed_time_s >= 1, low_speed_limit_bytes_per_s >= 1)");
  if (retry.max_attempts < 1 || !(retry.initial_backoff_s >= 0) ||
      !(retry.backoff_multiplier >= 1) ||
      !(retry.max_backoff_s >= retry.initial_backoff_s))
    return InvalidArgumentError(
        "S3 retry policy: need max_attempts >= 1, initial_backoff_s >= 0, "
        "backoff_multiplier >= 1, max_backoff_s >= initial_backoff_s");
  if (part_size_bytes < kMinPartBytes || part_size_bytes > kMaxPartBytes)
    return bad("part_size_bytes",
               std::to_string(part_size_bytes),
               "S3 parts are 5 MiB to 5 GiB");
  if (list_max_keys < 1 || list_max_keys > 1000)
    return bad(
        "list_max_keys", std::to_string(list_max_keys), "must be 1-1000");
  return Status::Ok();
}

// ---------------------------------------------------------------------------
// Requests

struct S3Client::Request {
  std::string method;  // GET, HEAD, PUT, POST, DELETE.
  std::string key;     // Empty: the bucket itself.
  // Name-value pairs in name order, not yet encoded.
  std::vector<std::pair<std::string, std::string>> query;
  // The body: `memory`, or `length` bytes of `fd` from `offset`.
  std::string_view memory;
  int fd = -1;
  uint64_t offset = 0;
  uint64_t length = 0;
  std::string payload_sha256;  // Empty: computed from `memory`.
  std::string content_type;
  std::string range;  // A byte range to GET, "0-0".
};

struct S3Client::Response {
  long status = 0;
  std::string body;
  std::string etag;
  uint64_t content_length = 0;
  Time last_modified;
};

// What one attempt gave: an answer, or a transport error, or a failure to
// read the body from its file.
struct S3Client::Attempted {
  Response response;
  CURLcode curl_code = CURLE_OK;
  std::string curl_error;
  Status body_error;
};

namespace {

// The state curl's callbacks share during one attempt.
struct Transfer {
  std::string_view memory;
  int fd = -1;
  uint64_t offset = 0;
  uint64_t length = 0;
  uint64_t position = 0;
  Status read_error;
  std::string* body = nullptr;
  std::string* etag = nullptr;
  uint64_t* content_length = nullptr;
  Time* last_modified = nullptr;
};

size_t ReadBody(char* buffer, size_t size, size_t count, void* user) {
  auto* t = static_cast<Transfer*>(user);
  const size_t want = std::min<uint64_t>(size * count, t->length - t->position);
  if (t->fd < 0) {
    std::memcpy(buffer, t->memory.data() + t->position, want);
    t->position += want;
    return want;
  }
  ssize_t n = 0;
  do {
    n = ::pread(
        t->fd, buffer, want, static_cast<off_t>(t->offset + t->position));
  } while (n < 0 && errno == EINTR);
  if (n < 0 || (n == 0 && want > 0)) {
    t->read_error = IoError(n < 0 ? std::string("read: ") + std::strerror(errno)
                                  : "file shrank while it was uploaded");
    return CURL_READFUNC_ABORT;
  }
  t->position += static_cast<uint64_t>(n);
  return static_cast<size_t>(n);
}

// curl rewinds the body when it sends it again on a fresh connection.
int SeekBody(void* user, curl_off_t offset, int origin) {
  auto* t = static_cast<Transfer*>(user);
  if (origin != SEEK_SET || offset < 0 ||
      static_cast<uint64_t>(offset) > t->length)
    return CURL_SEEKFUNC_CANTSEEK;
  t->position = static_cast<uint64_t>(offset);
  return CURL_SEEKFUNC_OK;
}

size_t WriteBody(char* data, size_t size, size_t count, void* user) {
  static_cast<Transfer*>(user)->body->append(data, size * count);
  return size * count;
}

size_t OnHeader(char* data, size_t size, size_t count, void* user) {
  auto* t = static_cast<Transfer*>(user);
  const std::string_view line(data, size * count);
  const size_t colon = line.find(':');
  if (line.starts_with("HTTP/")) {  // A new answer (after 100 Continue).
    t->etag->clear();
    *t->content_length = 0;
  }
  if (colon == std::string_view::npos) return size * count;
  std::string name(line.substr(0, colon));
  std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) {
    return static_cast<char>(std::tolower(c));
  });
  std::string_view value = line.substr(colon + 1);
  while (!value.empty() && (value.front() == ' ' || value.front() == '\t'))
    value.remove_prefix(1);
  while (!value.empty() && (value.back() == '\r' || value.back() == '\n'))
    value.remove_suffix(1);
  if (name == "etag") *t->etag = value;
  if (name == "content-length")
    *t->content_length = std::strtoull(std::string(value).c_str(), nullptr, 10);
  if (name == "last-modified") {
    const time_t when = curl_getdate(std::string(value).c_str(), nullptr);
    if (when >= 0)
      *t->last_modified = Time::FromNs(int64_t{when} * 1'000'000'000);
  }
  return size * count;
}

// The method-specific options: how the body goes out (if there is one).
void SetMethod(CURL* curl, const std::string& method, uint64_t length) {
  if (method == "HEAD") {
    curl_easy_setopt(curl, CURLOPT_NOBODY, 1L);
  } else if (method == "PUT") {
    curl_easy_setopt(curl, CURLOPT_UPLOAD, 1L);
    curl_easy_setopt(
        curl, CURLOPT_INFILESIZE_LARGE, static_cast<curl_off_t>(length));
  } else if (method == "POST") {
    curl_easy_setopt(curl, CURLOPT_POST, 1L);
    curl_easy_setopt(
        curl, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(length));
  } else if (method != "GET") {
    curl_easy_setopt(curl, CURLOPT_CUSTOMREQUEST, method.c_str());
  }
}

}  // namespace

// ---------------------------------------------------------------------------
// S3Client

StatusOr<std::unique_ptr<S3Client>> S3Client::Create(S3ClientOptions options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  InitCurlOnce();
  return std::unique_ptr<S3Client>(new S3Client(std::move(options)));
}

S3Client::S3Client(S3ClientOptions options)
    : options_(std::move(options)),
      sigv4_("aws:amz:" + options_.region + ":s3"),
      jitter_(options_.retry.seed) {}

S3Client::~S3Client() {
  for (void* handle : idle_handles_) curl_easy_cleanup(handle);
}

void* S3Client::TakeHandle() {
  {
    std::lock_guard lock(mu_);
    if (!idle_handles_.empty()) {
      void* handle = idle_handles_.back();
      idle_handles_.pop_back();
      return handle;
    }
  }
  return curl_easy_init();
}

void S3Client::ReturnHandle(void* handle) {
  std::lock_guard lock(mu_);
  idle_handles_.push_back(handle);
}

double RetryWaitS(const S3RetryPolicy& policy,
                  int attempt,
                  std::mt19937_64& rng) {
  const double wait_s =
      std::min(policy.max_backoff_s,
               policy.initial_backoff_s *
                   std::pow(policy.backoff_multiplier, attempt - 2));
  return std::uniform_real_distribution<double>(wait_s / 2, wait_s)(rng);
}

Duration S3Client::Backoff(int attempt) {
  std::lock_guard lock(mu_);
  return Duration::FromSeconds(RetryWaitS(options_.retry, attempt, jitter_));
}

std::string S3Client::Url(const Request& request) const {
  std::string url = options_.endpoint_url + "/" + options_.bucket;
  if (!request.key.empty()) url += "/" + UriEncode(request.key, true);
  for (size_t i = 0; i < request.query.size(); ++i) {
    const auto& [name, value] = request.query[i];
    url += (i == 0 ? "?" : "&") + UriEncode(name, false) + "=" +
           UriEncode(value, false);
  }
  return url;
}

void S3Client::SetConnectionOptions(void* curl) const {
  curl_easy_setopt(curl, CURLOPT_AWS_SIGV4, sigv4_.c_str());
  // Not CURLOPT_USERPWD: access keys may hold a colon.
  curl_easy_setopt(
      curl, CURLOPT_USERNAME, options_.credentials.access_key_id.c_str());
  curl_easy_setopt(
      curl, CURLOPT_PASSWORD, options_.credentials.secret_access_key.c_str());
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
  curl_easy_setopt(
      curl,
      CURLOPT_CONNECTTIMEOUT_MS,
      static_cast<long>(std::ceil(options_.connect_timeout_s * 1000)));
  curl_easy_setopt(curl,
                   CURLOPT_LOW_SPEED_LIMIT,
                   static_cast<long>(options_.low_speed_limit_bytes_per_s));
  curl_easy_setopt(curl,
                   CURLOPT_LOW_SPEED_TIME,
                   static_cast<long>(std::ceil(options_.low_speed_time_s)));
}

S3Client::Attempted S3Client::Attempt(const Request& request) {
  Attempted out;
  CURL* curl = TakeHandle();
  if (curl == nullptr) {
    out.curl_code = CURLE_OUT_OF_MEMORY;
    return out;
  }
  curl_easy_reset(curl);  // Keeps the handle's connections.
  const std::string url = Url(request);
  const uint64_t length =
      request.fd >= 0 ? request.length : request.memory.size();
  Transfer t{request.memory, request.fd, request.offset, length};
  t.body = &out.response.body;
  t.etag = &out.response.etag;
  t.content_length = &out.response.content_length;
  t.last_modified = &out.response.last_modified;
  const std::string payload_sha256 = request.payload_sha256.empty()
                                         ? Sha256Hex(request.memory)
                                         : request.payload_sha256;
  curl_slist* headers = curl_slist_append(
      nullptr, ("x-amz-content-sha256: " + payload_sha256).c_str());
  if (!request.content_type.empty())
    headers = curl_slist_append(
        headers, ("Content-Type: " + request.content_type).c_str());
  char error[CURL_ERROR_SIZE] = {};
  SetConnectionOptions(curl);
  curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
  curl_easy_setopt(curl, CURLOPT_HTTPHEADER, headers);
  curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, error);
  curl_easy_setopt(curl, CURLOPT_READFUNCTION, ReadBody);
  curl_easy_setopt(curl, CURLOPT_READDATA, &t);
  curl_easy_setopt(curl, CURLOPT_SEEKFUNCTION, SeekBody);
  curl_easy_setopt(curl, CURLOPT_SEEKDATA, &t);
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, WriteBody);
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &t);
  curl_easy_setopt(curl, CURLOPT_HEADERFUNCTION, OnHeader);
  curl_easy_setopt(curl, CURLOPT_HEADERDATA, &t);
  SetMethod(curl, request.method, length);
  if (!request.range.empty())
    curl_easy_setopt(curl, CURLOPT_RANGE, request.range.c_str());
  ++requests_sent_;
  out.curl_code = curl_easy_perform(curl);
  curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &out.response.status);
  curl_slist_free_all(headers);
  ReturnHandle(curl);
  out.curl_error = error[0] != '\0' ? error : curl_easy_strerror(out.curl_code);
  out.body_error = t.read_error;
  return out;
}

StatusOr<S3Client::Response> S3Client::Send(
    const Request& request, std::initializer_list<long> ok_statuses) {
  const std::string context = options_.endpoint_url + "/" + options_.bucket +
                              (request.key.empty() ? "" : "/" + request.key);
  StoreMetrics& metrics = StoreMetrics::Global();
  for (int attempt = 1;; ++attempt) {
    const auto sent = std::chrono::steady_clock::now();
    Attempted a = Attempt(request);
    metrics.ObserveObjectRequest(
        request.method,
        std::chrono::duration<double>(std::chrono::steady_clock::now() - sent)
            .count());
    if (!a.body_error.ok()) return a.body_error.WithContext(context);
    const bool last = attempt >= options_.retry.max_attempts;
    if (a.curl_code != CURLE_OK) {
      if (IsRetryableCurl(a.curl_code) && !last) {
        std::this_thread::sleep_for(
            std::chrono::nanoseconds(Backoff(attempt + 1).ns()));
        continue;
      }
      metrics.CountObjectError(request.method);
      const std::string what = IsRetryableCurl(a.curl_code)
                                   ? "object store unavailable: "
                                   : "object store request failed: ";
      return Status(
          StatusCodeForCurl(a.curl_code),
          what + request.method + ": " + a.curl_error + Attempts(attempt),
          context);
    }
    const long status = a.response.status;
    if (std::find(ok_statuses.begin(), ok_statuses.end(), status) !=
        ok_statuses.end())
      return std::move(a.response);
    const internal::S3ErrorBody error =
        internal::ParseS3ErrorBody(a.response.body);
    const bool retryable = IsRetryableHttp(status, error.code);
    if (retryable && !last) {
      std::this_thread::sleep_for(
          std::chrono::nanoseconds(Backoff(attempt + 1).ns()));
      continue;
    }
    // A missing key is an answer, not a failure of the store.
    if (status != 404) metrics.CountObjectError(request.method);
    std::string message = (retryable ? "object store unavailable: " : "") +
                          request.method + " answered HTTP " +
                          std::to_string(status);
    if (!error.code.empty()) message += " " + error.code;
    if (!error.message.empty()) message += ": " + error.message;
    return Status(StatusCodeForS3(status, error.code),
                  message + Attempts(attempt),
                  context);
  }
}

Status S3Client::CreateBucket() {
  Request request{.method = "PUT"};
  return Send(request, {200}).status();
}

Status S3Client::CheckBucket() {
  Request request{.method = "GET",
                  .query = {{"list-type", "2"}, {"max-keys", "1"}}};
  return Send(request, {200}).status();
}

Status S3Client::PutObject(const std::string& key, std::string_view bytes) {
  Request request{.method = "PUT", .key = key, .memory = bytes};
  return Send(request, {200}).status();
}

StatusOr<std::string> S3Client::GetObject(const std::string& key) {
  Request request{.method = "GET", .key = key};
  RFS_ASSIGN_OR_RETURN(Response response, Send(request, {200}));
  return std::move(response.body);
}

StatusOr<std::optional<S3ObjectInfo>> S3Client::HeadObject(
    const std::string& key) {
  Request request{.method = "HEAD", .key = key};
  auto head = Send(request, {200, 404});
  if (!head.ok() && head.status().code() != StatusCode::kIoError) {
    // A HEAD answer has no body, so no S3 error code: a one-byte GET of the
    // same key gets the code and message (SignatureDoesNotMatch, ...).
    Request probe{.method = "GET", .key = key, .range = "0-0"};
    const auto got = Send(probe, {200, 206, 404, 416});
    if (!got.ok()) return got.status();
  }
  RFS_ASSIGN_OR_RETURN(const Response response, std::move(head));
  if (response.status == 404) return std::optional<S3ObjectInfo>();
  return std::optional(S3ObjectInfo{.key = key,
                                    .size_bytes = response.content_length,
                                    .last_modified = response.last_modified,
                                    .etag = response.etag});
}

Status S3Client::DeleteObject(const std::string& key) {
  Request request{.method = "DELETE", .key = key};
  return Send(request, {200, 204}).status();
}

Status S3Client::ListObjects(
    const std::string& prefix,
    const std::function<Status(const S3ObjectInfo&)>& visit) {
  std::string token;
  do {
    Request request{.method = "GET"};
    if (!token.empty()) request.query.emplace_back("continuation-token", token);
    request.query.emplace_back("list-type", "2");
    request.query.emplace_back("max-keys",
                               std::to_string(options_.list_max_keys));
    request.query.emplace_back("prefix", prefix);
    RFS_ASSIGN_OR_RETURN(const Response response, Send(request, {200}));
    auto page = internal::ParseListObjectsV2(response.body);
    if (!page.ok()) return page.status().WithContext(options_.endpoint_url);
    for (const internal::S3ListedObject& object : page->objects) {
      RFS_RETURN_IF_ERROR(
          visit(S3ObjectInfo{.key = object.key,
                             .size_bytes = object.size_bytes,
                             .last_modified = object.last_modified,
                             .etag = object.etag}));
    }
    token = page->is_truncated ? page->next_continuation_token : "";
  } while (!token.empty());
  return Status::Ok();
}

// ---------------------------------------------------------------------------
// Uploads from files

Status S3Client::PutObjectFromFile(const std::string& key,
                                   const fs::path& file,
                                   const std::string& sha256_hex) {
  ReadOnlyFile in(file);
  if (in.fd() < 0) return FileError(errno, "open", file);
  struct stat st {};
  if (::fstat(in.fd(), &st) != 0) return FileError(errno, "fstat", file);
  if (!S_ISREG(st.st_mode))
    return InvalidArgumentError("not a regular file", file.string());
  const auto size = static_cast<uint64_t>(st.st_size);
  if (size > options_.multipart_threshold_bytes) {
    const Status put = PutMultipart(key, in.fd(), size);
    return put.ok() ? put : put.WithContext(file.string());
  }
  Request request{.method = "PUT", .key = key, .fd = in.fd(), .length = size};
  if (IsSha256Hex(sha256_hex)) {
    request.payload_sha256 = sha256_hex;
  } else {
    auto hash = HashFileRange(in.fd(), 0, size);
    if (!hash.ok()) return hash.status().WithContext(file.string());
    request.payload_sha256 = *hash;
  }
  const Status put = Send(request, {200}).status();
  return put.ok() ? put : put.WithContext(file.string());
}

Status S3Client::PutMultipart(const std::string& key,
                              int fd,
                              uint64_t size_bytes) {
  const uint64_t part = options_.part_size_bytes;
  const uint64_t parts = (size_bytes + part - 1) / part;
  if (parts > kMaxParts)
    return InvalidArgumentError(
        "file needs " + std::to_string(parts) + " parts of " +
        std::to_string(part) +
        " bytes; S3 allows 10000: raise part_size_bytes");
  Request create{.method = "POST",
                 .key = key,
                 .query = {{"uploads", ""}},
                 .content_type = "application/octet-stream"};
  RFS_ASSIGN_OR_RETURN(const Response created, Send(create, {200}));
  RFS_ASSIGN_OR_RETURN(const std::string upload_id,
                       internal::ParseInitiateMultipartUpload(created.body));
  std::vector<std::string> etags;
  Status status;
  for (uint64_t i = 0; i < parts && status.ok(); ++i) {
    auto etag = UploadPart(key,
                           upload_id,
                           static_cast<int>(i + 1),
                           fd,
                           i * part,
                           std::min(part, size_bytes - i * part));
    if (etag.ok())
      etags.push_back(*std::move(etag));
    else
      status = etag.status();
  }
  if (status.ok()) status = CompleteMultipart(key, upload_id, etags);
  if (status.code() == StatusCode::kNotFound) {
    // NoSuchUpload to a retried completion: the first one may have gone
    // through with its answer lost. The object then has the file's size.
    auto head = HeadObject(key);
    if (head.ok() && *head && (*head)->size_bytes == size_bytes)
      return Status::Ok();
  }
  if (status.ok()) return status;
  // Parts of an unfinished upload are stored (and billed) until aborted.
  Request abort{
      .method = "DELETE", .key = key, .query = {{"uploadId", upload_id}}};
  (void)Send(abort, {200, 204, 404});
  return status;
}

StatusOr<std::string> S3Client::UploadPart(const std::string& key,
                                           const std::string& upload_id,
                                           int part_number,
                                           int fd,
                                           uint64_t offset,
                                           uint64_t length) {
  RFS_ASSIGN_OR_RETURN(std::string hash, HashFileRange(fd, offset, length));
  Request request{.method = "PUT",
                  .key = key,
                  .query = {{"partNumber", std::to_string(part_number)},
                            {"uploadId", upload_id}},
                  .fd = fd,
                  .offset = offset,
                  .length = length,
                  .payload_sha256 = std::move(hash)};
  RFS_ASSIGN_OR_RETURN(Response response, Send(request, {200}));
  if (response.etag.empty())
    return InternalError("S3 answered part " + std::to_string(part_number) +
                         " without an ETag");
  return std::move(response.etag);
}

Status S3Client::CompleteMultipart(const std::string& key,
                                   const std::string& upload_id,
                                   const std::vector<std::string>& etags) {
  std::string xml = "<CompleteMultipartUpload>";
  for (size_t i = 0; i < etags.size(); ++i) {
    xml += "<Part><PartNumber>" + std::to_string(i + 1) +
           "</PartNumber><ETag>" + internal::XmlEscape(etags[i]) +
           "</ETag></Part>";
  }
  xml += "</CompleteMultipartUpload>";
  Request request{.method = "POST",
                  .key = key,
                  .query = {{"uploadId", upload_id}},
                  .memory = xml,
                  .content_type = "application/xml"};
  RFS_ASSIGN_OR_RETURN(const Response response, Send(request, {200}));
  RFS_ASSIGN_OR_RETURN(const auto error,
                       internal::ParseCompleteMultipartUpload(response.body));
  if (!error) return Status::Ok();
  return Status(StatusCodeForS3(200, error->code),
                "completing the multipart upload failed: " + error->code +
                    ": " + error->message,
                options_.endpoint_url + "/" + options_.bucket + "/" + key);
}

}  // namespace rfs::storage
