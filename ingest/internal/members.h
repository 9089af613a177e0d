#ifndef RFS_INGEST_INTERNAL_MEMBERS_H_
#define RFS_INGEST_INTERNAL_MEMBERS_H_

#include <cstdio>
#include <filesystem>
#include <string>

#include "core/status.h"
#include "ingest/bundle_sink.h"
#include "ingest/stream_reader.h"
#include "ingest/validation.h"

// The bundle members that are not CSV streams: landmarks.json and images.
namespace rfs::ingest::internal {

// landmarks.json: bounded in size, parsed whole.
class LandmarksMember : public MemberHandler {
 public:
  LandmarksMember(ValidationReport& r, BundleSink& sink)
      : report_(r), sink_(sink) {}
  int64_t count = 0;

  void Feed(std::string_view chunk) override { text_.append(chunk); }
  Status Finish() override;

 private:
  ValidationReport& report_;
  BundleSink& sink_;
  std::string text_;
};

// An image: spooled to a file while it is hashed.
class BlobMember : public MemberHandler {
 public:
  BlobMember(std::string member,
             std::filesystem::path spool_file,
             BundleSink& sink)
      : member_(std::move(member)),
        spool_file_(std::move(spool_file)),
        sink_(sink) {
    if (!spool_file_.empty()) {
      out_ = std::fopen(spool_file_.c_str(), "wb");
      if (out_ == nullptr)
        error_ = IoError("cannot create spool file", spool_file_.string());
    }
  }
  ~BlobMember() override { Abandon(); }

  void Feed(std::string_view chunk) override {
    if (out_ != nullptr && error_.ok() &&
        std::fwrite(chunk.data(), 1, chunk.size(), out_) != chunk.size()) {
      error_ = IoError("spool write failed", spool_file_.string());
    }
  }
  void set_verified(std::string sha256, uint64_t size) {
    sha256_ = std::move(sha256);
    size_ = size;
  }
  Status Finish() override {
    if (out_ != nullptr) {
      if (std::fclose(out_) != 0 && error_.ok())
        error_ = IoError("spool close failed", spool_file_.string());
      out_ = nullptr;
    }
    RFS_RETURN_IF_ERROR(error_);
    Status s = sink_.OnBlob(member_, sha256_, size_, spool_file_);
    Abandon();
    return s;
  }
  void Abandon() override {
    if (out_ != nullptr) {
      std::fclose(out_);
      out_ = nullptr;
    }
    std::error_code ec;
    if (!spool_file_.empty()) std::filesystem::remove(spool_file_, ec);
  }

 private:
  std::string member_;
  std::filesystem::path spool_file_;
  BundleSink& sink_;
  std::FILE* out_ = nullptr;
  Status error_;
  std::string sha256_;
  uint64_t size_ = 0;
};

}  // namespace rfs::ingest::internal

#endif  // RFS_INGEST_INTERNAL_MEMBERS_H_
