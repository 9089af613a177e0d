#include "server/upload/upload_client.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "core/encoding.h"
#include "core/text.h"
#include "server/http/httplib_include.h"
#include "storage/sha256.h"

namespace rfs::server::upload {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

struct Url {
  std::string origin;  // scheme://host:port
  std::string prefix;  // "" or "/something"
};

StatusOr<Url> ParseUrl(const std::string& url) {
  const size_t scheme_end = url.find("://");
  if (scheme_end == std::string::npos) {
    return InvalidArgumentError("'" + url + "' is not an http(s) URL",
                                "--server");
  }
  const std::string scheme = url.substr(0, scheme_end);
  if (scheme != "http" && scheme != "https") {
    return InvalidArgumentError("the scheme must be http or https", "--server");
  }
  const size_t path = url.find('/', scheme_end + 3);
  Url out;
  out.origin = url.substr(0, path);
  if (path != std::string::npos) {
    out.prefix = url.substr(path);
    while (!out.prefix.empty() && out.prefix.back() == '/')
      out.prefix.pop_back();
  }
  if (out.origin.size() <= scheme_end + 3) {
    return InvalidArgumentError("the URL has no host", "--server");
  }
  return out;
}

// The message of an API error body, or the status line.
std::string ErrorMessage(const httplib::Response& res) {
  const auto body = nlohmann::json::parse(res.body, nullptr, false);
  std::string message;
  if (body.is_object() && body.contains("error") && body["error"].is_object()) {
    const auto& e = body["error"];
    if (e.contains("code") && e["code"].is_string()) {
      message = e["code"].get<std::string>() + ": ";
    }
    if (e.contains("message") && e["message"].is_string()) {
      message += e["message"].get<std::string>();
    }
  }
  return "HTTP " + std::to_string(res.status) +
         (message.empty() ? "" : " (" + message + ")");
}

std::string ErrorScope(const httplib::Response& res) {
  const auto body = nlohmann::json::parse(res.body, nullptr, false);
  if (body.is_object() && body.contains("error") &&
      body["error"].contains("details") &&
      body["error"]["details"].is_object() &&
      body["error"]["details"].contains("scope") &&
      body["error"]["details"]["scope"].is_string()) {
    return body["error"]["details"]["scope"].get<std::string>();
  }
  return "";
}

// A status for responses nothing can fix by retrying.
Status Refused(const httplib::Response& res, const std::string& what) {
  const std::string m = what + ": " + ErrorMessage(res);
  if (res.status == 401 || res.status == 403) {
    return FailedPreconditionError(m);
  }
  return InvalidArgumentError(m);
}

// A header holding a non-negative decimal integer.
std::optional<uint64_t> ParseCount(const std::string& text) {
  const std::optional<int64_t> v = ParseNonNegative(text);
  if (!v) return std::nullopt;
  return static_cast<uint64_t>(*v);
}

// Transport failures that retrying cannot fix.
std::optional<Status> FatalTransport(httplib::Error e) {
  if (e == httplib::Error::SSLServerVerification) {
    return FailedPreconditionError(
        "the server's TLS certificate is not trusted (give its CA with "
        "--ca-cert)");
  }
  if (e == httplib::Error::SSLLoadingCerts) {
    return InvalidArgumentError("cannot load the CA certificates", "--ca-cert");
  }
  return std::nullopt;
}

std::string Seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f s", s);
  return buf;
}

bool IsRetryableStatus(int status) {
  return status == 408 || status == 409 || status == 423 || status == 429 ||
         status >= 500;
}

class Uploader {
 public:
  Uploader(const std::filesystem::path& bundle,
           const UploadClientOptions& options,
           Url url)
      : bundle_(bundle),
        o_(options),
        url_(std::move(url)),
        chunk_(std::max(options.chunk_bytes, uint64_t{1})),
        last_success_(Clock::now()) {}

  UploadResult Run();

 private:
  httplib::Client& Client();
  void Reset() { client_.reset(); }
  httplib::Headers Tus() const { return {{"Tus-Resumable", "1.0.0"}}; }
  std::string UploadsPath() const { return url_.prefix + "/api/v1/uploads"; }
  // The path of an upload from its Location (absolute URL or path).
  std::string PathOf(const std::string& location) const;

  // A request worked: the give-up clock and the backoff start again.
  void Succeeded() {
    last_success_ = Clock::now();
    failures_in_a_row_ = 0;
  }
  // A request failed in a way that may pass: waits the backoff. False when
  // nothing has worked for give_up_after_s (then status_ says why).
  bool Failed(const std::string& why);
  void Report(const std::string& phase, const std::string& note = "");

  Status Hash();
  // Finds an unfinished upload of this bundle or creates one.
  StatusOr<bool> Locate();
  // HEAD: the server's offset. false on a transient failure (retry).
  StatusOr<bool> Head();
  // Sends the chunk at offset_. false on a transient failure (re-HEAD).
  StatusOr<bool> SendChunk();
  Status WaitForIngest();

  const std::filesystem::path bundle_;
  const UploadClientOptions o_;
  const Url url_;
  std::unique_ptr<httplib::Client> client_;
  int fd_ = -1;
  std::string chunk_buffer_;
  uint64_t size_ = 0;
  std::string sha256_;
  std::string path_;  // The upload's path; empty before creation.
  uint64_t offset_ = 0;
  uint64_t chunk_;
  int good_in_a_row_ = 0;
  int failures_in_a_row_ = 0;
  int mismatch_restarts_ = 0;
  Clock::time_point last_success_;
  std::optional<Clock::time_point> first_byte_;
  uint64_t session_start_offset_ = 0;
  std::mt19937 jitter_{std::random_device{}()};
  UploadResult result_;
  Status give_up_;
  // Set by Transport() for failures retrying cannot fix.
  bool fatal_ = false;

  // A request that got no response: fatal or retried after the backoff.
  bool Transport(const httplib::Result& res, const std::string& what) {
    if (auto fatal = FatalTransport(res.error())) {
      give_up_ = *fatal;
      fatal_ = true;
      return false;
    }
    return Failed(what + ": " + httplib::to_string(res.error()));
  }
};

httplib::Client& Uploader::Client() {
  if (!client_) {
    client_ = std::make_unique<httplib::Client>(url_.origin);
    auto split = [](double s, auto f) {
      const auto us = static_cast<int64_t>(s * 1e6);
      f(static_cast<time_t>(us / 1'000'000),
        static_cast<time_t>(us % 1'000'000));
    };
    split(o_.connect_timeout_s,
          [&](time_t s, time_t us) { client_->set_connection_timeout(s, us); });
    split(o_.io_timeout_s,
          [&](time_t s, time_t us) { client_->set_read_timeout(s, us); });
    split(o_.io_timeout_s,
          [&](time_t s, time_t us) { client_->set_write_timeout(s, us); });
    client_->set_keep_alive(true);
    client_->set_bearer_token_auth(o_.token);
    if (!o_.ca_cert_file.empty()) client_->set_ca_cert_path(o_.ca_cert_file);
    client_->enable_server_certificate_verification(o_.verify_tls);
  }
  return *client_;
}

std::string Uploader::PathOf(const std::string& location) const {
  const size_t scheme = location.find("://");
  if (scheme == std::string::npos) return location;
  const size_t path = location.find('/', scheme + 3);
  return path == std::string::npos ? "/" : location.substr(path);
}

bool Uploader::Failed(const std::string& why) {
  if (fatal_) return false;
  ++result_.failures;
  ++failures_in_a_row_;
  Reset();
  if (SecondsSince(last_success_) > o_.give_up_after_s) {
    give_up_ = FailedPreconditionError(
        "no request to " + o_.server_url + " has worked for " +
        Seconds(o_.give_up_after_s) + "; last problem: " + why);
    result_.unavailable = true;
    return false;
  }
  const double base =
      std::min(o_.max_backoff_s,
               o_.initial_backoff_s *
                   std::pow(2.0, std::min(failures_in_a_row_ - 1, 30)));
  std::uniform_real_distribution<double> spread(0.9, 1.1);
  const double wait_s = std::max(0.0, base * spread(jitter_));
  Report("retrying", why);
  std::this_thread::sleep_for(
      std::chrono::microseconds(static_cast<int64_t>(wait_s * 1e6)));
  return true;
}

void Uploader::Report(const std::string& phase, const std::string& note) {
  if (!o_.on_progress) return;
  UploadProgress p;
  p.phase = phase;
  p.acknowledged_bytes = offset_;
  p.total_bytes = size_;
  p.note = note;
  if (first_byte_) {
    const double elapsed = SecondsSince(*first_byte_);
    if (elapsed > 0 && offset_ > session_start_offset_) {
      p.rate_bytes_per_s =
          static_cast<double>(offset_ - session_start_offset_) / elapsed;
      p.eta_s = static_cast<double>(size_ - offset_) / p.rate_bytes_per_s;
    }
  }
  o_.on_progress(p);
}

Status Uploader::Hash() {
  Report("hashing");
  RFS_ASSIGN_OR_RETURN(sha256_, storage::Sha256OfFile(bundle_));
  return Status::Ok();
}

StatusOr<bool> Uploader::Locate() {
  // An unfinished upload of these bytes by this token: go on with it.
  if (result_.restarts == 0) {
    auto res = Client().Get(
        UploadsPath() + "?state=receiving&sha256=" + sha256_ + "&limit=20",
        Tus());
    if (!res) {
      return Transport(res, "listing uploads") ? StatusOr<bool>(false)
                                               : StatusOr<bool>(give_up_);
    }
    if (res->status == 200) {
      Succeeded();
      const auto body = nlohmann::json::parse(res->body, nullptr, false);
      if (body.is_object() && body.contains("uploads")) {
        for (const auto& u : body["uploads"]) {
          if (u.value("length", int64_t{-1}) == static_cast<int64_t>(size_) &&
              u.value("sha256", std::string()) == sha256_ &&
              u.value("state", std::string()) == "receiving") {
            path_ = u.value("url", std::string());
            result_.upload_id = u.value("id", std::string());
            result_.resumed = true;
            return true;
          }
        }
      }
    } else if (res->status == 401 || res->status == 403) {
      return Refused(*res, "listing uploads");
    } else if (IsRetryableStatus(res->status)) {
      return Failed(ErrorMessage(*res)) ? StatusOr<bool>(false)
                                        : StatusOr<bool>(give_up_);
    }
  }
  httplib::Headers headers = Tus();
  headers.emplace("Upload-Length", std::to_string(size_));
  headers.emplace("Upload-Metadata",
                  "filename " + Base64Encode(bundle_.filename().string()) +
                      ",sha256 " + Base64Encode(sha256_));
  auto res = Client().Post(UploadsPath(), headers, "", "application/json");
  if (!res) {
    return Transport(res, "creating the upload") ? StatusOr<bool>(false)
                                                 : StatusOr<bool>(give_up_);
  }
  if (res->status == 201) {
    Succeeded();
    path_ = PathOf(res->get_header_value("Location"));
    const auto body = nlohmann::json::parse(res->body, nullptr, false);
    if (body.is_object()) result_.upload_id = body.value("id", std::string());
    offset_ = 0;
    return true;
  }
  if (IsRetryableStatus(res->status)) {
    return Failed(ErrorMessage(*res)) ? StatusOr<bool>(false)
                                      : StatusOr<bool>(give_up_);
  }
  return Refused(*res, "creating the upload");
}

StatusOr<bool> Uploader::Head() {
  auto res = Client().Head(path_, Tus());
  if (!res) {
    return Transport(res, "HEAD") ? StatusOr<bool>(false)
                                  : StatusOr<bool>(give_up_);
  }
  if (res->status == 200) {
    Succeeded();
    const auto offset = ParseCount(res->get_header_value("Upload-Offset"));
    if (!offset || *offset > size_) {
      return InternalError("the server's Upload-Offset '" +
                           res->get_header_value("Upload-Offset") +
                           "' makes no sense for this bundle");
    }
    offset_ = *offset;
    if (res->has_header("Rfs-Job")) {
      if (auto job = ParseCount(res->get_header_value("Rfs-Job"))) {
        result_.job_id = static_cast<int64_t>(*job);
      }
    }
    return true;
  }
  if (res->status == 404 || res->status == 410) {
    // The server lost the upload (expired, deleted, failed): start over.
    Succeeded();
    path_.clear();
    offset_ = 0;
    ++result_.restarts;
    if (result_.restarts > 5) {
      return FailedPreconditionError("the server lost the upload " +
                                     std::to_string(result_.restarts) +
                                     " times: " + ErrorMessage(*res));
    }
    return false;
  }
  if (IsRetryableStatus(res->status)) {
    return Failed("HEAD: " + ErrorMessage(*res)) ? StatusOr<bool>(false)
                                                 : StatusOr<bool>(give_up_);
  }
  return Refused(*res, "HEAD");
}

StatusOr<bool> Uploader::SendChunk() {
  const uint64_t n = std::min(chunk_, size_ - offset_);
  // One buffer for every chunk: a fresh multi-megabyte allocation per chunk
  // costs a page fault per 4 KiB, which halved the throughput.
  if (chunk_buffer_.size() < n) chunk_buffer_.resize(n);
  char* const data = chunk_buffer_.data();
  uint64_t got = 0;
  while (got < n) {
    const ssize_t r =
        ::pread(fd_, data + got, n - got, static_cast<off_t>(offset_ + got));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return IoError("cannot read the bundle", bundle_.string());
    got += static_cast<uint64_t>(r);
  }
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int md_len = 0;
  if (EVP_Digest(data, n, md, &md_len, EVP_sha256(), nullptr) != 1) {
    return InternalError("OpenSSL SHA-256 failed");
  }
  const std::string digest(reinterpret_cast<const char*>(md), md_len);
  httplib::Headers headers = Tus();
  headers.emplace("Upload-Offset", std::to_string(offset_));
  headers.emplace("Upload-Checksum", "sha256 " + Base64Encode(digest));
  if (!first_byte_) {
    first_byte_ = Clock::now();
    session_start_offset_ = offset_;
  }
  result_.sent_bytes += n;
  // A content provider streams from the buffer; the plain overload would
  // copy the chunk into the request first.
  auto res = Client().Patch(
      path_,
      headers,
      n,
      [data, n](size_t offset, size_t length, httplib::DataSink& sink) {
        const size_t end = std::min<size_t>(n, offset + length);
        return sink.write(data + offset, end - offset);
      },
      "application/offset+octet-stream");
  if (!res) {
    // Most likely the link dropped inside the chunk: smaller ones next.
    chunk_ = std::max(o_.min_chunk_bytes, chunk_ / 2);
    good_in_a_row_ = 0;
    return Transport(res, "PATCH at " + std::to_string(offset_))
               ? StatusOr<bool>(false)
               : StatusOr<bool>(give_up_);
  }
  if (res->status == 204) {
    Succeeded();
    const auto offset = ParseCount(res->get_header_value("Upload-Offset"));
    if (!offset || *offset != offset_ + n) {
      return InternalError("the server acknowledged offset '" +
                           res->get_header_value("Upload-Offset") +
                           "' after a chunk ending at " +
                           std::to_string(offset_ + n));
    }
    offset_ = *offset;
    if (auto job = ParseCount(res->get_header_value("Rfs-Job"))) {
      result_.job_id = static_cast<int64_t>(*job);
    }
    if (++good_in_a_row_ >= 2 && chunk_ < o_.chunk_bytes) {
      chunk_ = std::min(o_.chunk_bytes, chunk_ * 2);
      good_in_a_row_ = 0;
    }
    Report("uploading");
    return true;
  }
  if (res->status == 460 && ErrorScope(*res) == "upload") {
    // The whole bundle did not hash to what was declared: it changed while
    // it was read, or bytes were corrupted past the chunk checksums. Once
    // more from scratch, with a fresh hash.
    if (++mismatch_restarts_ > 1) {
      return DataLossError(
          "the server's SHA-256 of the uploaded bundle does "
          "not match the bundle's: " +
          ErrorMessage(*res));
    }
    RFS_RETURN_IF_ERROR(Hash());
    path_.clear();
    offset_ = 0;
    ++result_.restarts;
    return false;
  }
  if (res->status == 460 || res->status == 404 || res->status == 410 ||
      IsRetryableStatus(res->status)) {
    if (res->status == 404 || res->status == 410) {
      Succeeded();
      return false;  // The HEAD that follows starts over.
    }
    return Failed("PATCH at " + std::to_string(offset_) + ": " +
                  ErrorMessage(*res))
               ? StatusOr<bool>(false)
               : StatusOr<bool>(give_up_);
  }
  return Refused(*res, "PATCH");
}

Status Uploader::WaitForIngest() {
  const auto start = Clock::now();
  while (true) {
    if (o_.ingest_timeout_s > 0 && SecondsSince(start) > o_.ingest_timeout_s) {
      return FailedPreconditionError(
          "the server did not finish the ingest in " +
          Seconds(o_.ingest_timeout_s));
    }
    auto res = Client().Get(path_, Tus());
    if (!res) {
      if (!Transport(res, "asking for the upload")) return give_up_;
      continue;
    }
    if (IsRetryableStatus(res->status)) {
      if (!Failed(ErrorMessage(*res))) return give_up_;
      continue;
    }
    if (res->status != 200) return Refused(*res, "asking for the upload");
    Succeeded();
    const auto body = nlohmann::json::parse(res->body, nullptr, false);
    if (!body.is_object()) return InternalError("the server sent no JSON");
    const std::string status = body.value("status", std::string());
    const nlohmann::json job =
        body.contains("job") ? body["job"] : nlohmann::json(nullptr);
    if (job.is_object() && job.contains("id")) {
      result_.job_id = job["id"].get<int64_t>();
    }
    if (status == "ingested") {
      result_.survey_id = body.value("survey_id", std::string());
      if (job.is_object() && job.contains("result") &&
          job["result"].is_object()) {
        result_.already_present = job["result"].value("already_present", false);
      }
      return Status::Ok();
    }
    if (status == "failed" || status == "cancelled" || status == "expired") {
      const nlohmann::json e =
          body.contains("error") ? body["error"] : nlohmann::json(nullptr);
      std::string code = "unknown", message = status;
      if (e.is_object()) {
        code = e.value("code", code);
        message = e.value("message", message);
        if (e.contains("details") && e["details"].is_object() &&
            e["details"].contains("problems") &&
            e["details"]["problems"].is_array()) {
          for (const auto& p : e["details"]["problems"]) {
            if (p.is_string()) message += "\n  " + p.get<std::string>();
          }
        }
      }
      const std::string m =
          "the server did not ingest the bundle (" + code + "): " + message;
      if (status == "cancelled") return CancelledError(m);
      if (code == "conflict") return AlreadyExistsError(m);
      if (code == "checksum_mismatch") return DataLossError(m);
      if (code == "invalid_bundle" || code == "invalid_input") {
        return InvalidArgumentError(m);
      }
      return InternalError(m);
    }
    if (job.is_object()) {
      UploadProgress p;
      p.phase = "ingesting";
      p.acknowledged_bytes = size_;
      p.total_bytes = size_;
      p.note =
          job.value("state", std::string()) + " " +
          std::to_string(static_cast<int>(100 * job.value("progress", 0.0))) +
          "% " + job.value("stage", std::string());
      if (o_.on_progress) o_.on_progress(p);
    }
    std::this_thread::sleep_for(std::chrono::microseconds(
        static_cast<int64_t>(o_.poll_interval_s * 1e6)));
  }
}

UploadResult Uploader::Run() {
  fd_ = ::open(bundle_.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) {
    result_.status = NotFoundError("cannot open the bundle", bundle_.string());
    return result_;
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd_};
  std::error_code ec;
  size_ = std::filesystem::file_size(bundle_, ec);
  result_.length_bytes = size_;
  if (ec || size_ == 0) {
    result_.status = InvalidArgumentError("the bundle is empty or unreadable",
                                          bundle_.string());
    return result_;
  }
  if (Status s = Hash(); !s.ok()) {
    result_.status = s;
    return result_;
  }
  auto fail = [&](const Status& s) {
    result_.status = s;
    result_.upload_url = path_.empty() ? "" : url_.origin + path_;
    return result_;
  };
  while (true) {
    if (path_.empty()) {
      auto located = Locate();
      if (!located.ok()) return fail(located.status());
      if (!*located) continue;
    }
    auto headed = Head();
    if (!headed.ok()) return fail(headed.status());
    if (!*headed) continue;
    bool broke = false;
    while (offset_ < size_ && !broke) {
      auto sent = SendChunk();
      if (!sent.ok()) return fail(sent.status());
      broke = !*sent;
    }
    if (!broke && offset_ == size_) break;
  }
  result_.upload_seconds = first_byte_ ? SecondsSince(*first_byte_) : 0.0;
  result_.upload_url = url_.origin + path_;
  if (result_.upload_id.empty()) {
    result_.upload_id = path_.substr(path_.rfind('/') + 1);
  }
  if (o_.wait_for_ingest) result_.status = WaitForIngest();
  return result_;
}

}  // namespace

UploadResult UploadBundle(const std::filesystem::path& bundle,
                          const UploadClientOptions& options) {
  auto url = ParseUrl(options.server_url);
  if (!url.ok()) {
    UploadResult r;
    r.status = url.status();
    return r;
  }
  return Uploader(bundle, options, std::move(*url)).Run();
}

}  // namespace rfs::server::upload
