#include "ingest/bundle_reader.h"

#include <archive.h>
#include <archive_entry.h>
#include <sys/stat.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <set>

#include "ingest/internal/members.h"
#include "storage/sha256.h"

namespace rfs::ingest {
namespace {

using internal::BlobMember;
using internal::LandmarksMember;

// The bundle file as libarchive reads it, hashed on the way through so the
// bundle's own SHA-256 costs no second pass.
struct RawFile {
  std::FILE* file = nullptr;
  storage::Sha256 hash;
  std::vector<char> buffer = std::vector<char>(1 << 20);
  bool failed = false;

  static la_ssize_t Read(archive*, void* client, const void** out) {
    auto* self = static_cast<RawFile*>(client);
    const size_t n =
        std::fread(self->buffer.data(), 1, self->buffer.size(), self->file);
    if (n == 0 && std::ferror(self->file)) {
      self->failed = true;
      return -1;
    }
    self->hash.Update(self->buffer.data(), n);
    if (out != nullptr) *out = self->buffer.data();
    return static_cast<la_ssize_t>(n);
  }
};

class Reader {
 public:
  Reader(const BundleReaderOptions& options,
         std::span<const StreamEntry> streams,
         BundleSink& sink,
         ValidationReport& report)
      : options_(options), streams_(streams), sink_(sink), report_(report) {}

  StatusOr<BundleStats> Run(const std::filesystem::path& path) {
    struct stat st;
    if (::stat(path.c_str(), &st) != 0) {
      Status s = NotFoundError("bundle not found", path.string());
      report_.AddError(path.filename().string(), 0, "", "file not found");
      return s;
    }
    if (!S_ISREG(st.st_mode)) {
      report_.AddError(
          path.filename().string(), 0, "", "is not a regular file");
      return InvalidArgumentError("not a regular file", path.string());
    }
    stats_.bundle_bytes = static_cast<uint64_t>(st.st_size);
    RawFile raw;
    raw.file = std::fopen(path.c_str(), "rb");
    if (raw.file == nullptr) {
      report_.AddError(path.filename().string(), 0, "", "cannot be opened");
      return IoError("cannot open", path.string());
    }
    archive* a = archive_read_new();
    archive_read_support_filter_none(a);
    archive_read_support_filter_zstd(a);
    archive_read_support_format_tar(a);
    StatusOr<BundleStats> result = InternalError("unreachable");
    if (archive_read_open(a, &raw, nullptr, &RawFile::Read, nullptr) !=
        ARCHIVE_OK) {
      result = FatalError(
          DataLossError(std::string("not a tar or tar.zst bundle: ") +
                        archive_error_string(a)));
    } else {
      result = ReadMembers(a);
    }
    if (result.ok()) {
      // The tar's end-of-archive blocks may leave file bytes libarchive never
      // asked for.
      while (RawFile::Read(a, &raw, nullptr) > 0) {
      }
      if (raw.failed) {
        result = FatalError(IoError("read failed", path.string()));
      } else {
        result->bundle_sha256 = raw.hash.FinalHex();
      }
    }
    std::fclose(raw.file);
    archive_read_free(a);
    return result;
  }

 private:
  Status FatalError(Status s, const std::string& file = "") {
    report_.AddStatus(file, 0, s);
    return s;
  }

  StatusOr<BundleStats> ReadMembers(archive* a) {
    archive_entry* entry = nullptr;
    while (true) {
      const int r = archive_read_next_header(a, &entry);
      if (r == ARCHIVE_EOF) break;
      if (r < ARCHIVE_WARN) {
        return FatalError(
            DataLossError(std::string("corrupt or truncated tar: ") +
                          archive_error_string(a)));
      }
      if (stats_.members == 0) {
        // The compression filter is known once the first header is read.
        stats_.compressed = archive_filter_count(a) > 1;
      }
      if (++stats_.members > options_.limits.max_members) {
        return FatalError(ResourceExhaustedError(
            "more than " + std::to_string(options_.limits.max_members) +
            " members"));
      }
      const char* raw_name = archive_entry_pathname(entry);
      const std::string name = raw_name != nullptr ? raw_name : "";
      RFS_RETURN_IF_ERROR(CheckEntry(entry, name));
      if (archive_entry_filetype(entry) == AE_IFDIR) continue;
      const uint64_t size = static_cast<uint64_t>(archive_entry_size(entry));
      if (stats_.members == 1) {
        if (name != kManifestMember) {
          return FatalError(
              InvalidArgumentError("the first member is '" + name +
                                   "'; manifest.json must come first"));
        }
        RFS_RETURN_IF_ERROR(ReadManifest(a, size));
        continue;
      }
      RFS_RETURN_IF_ERROR(ReadMember(a, name, size));
    }
    if (stats_.members == 0) {
      return FatalError(InvalidArgumentError(
          "the bundle holds no members (manifest.json is missing)"));
    }
    for (const auto& f : manifest_.files) {
      if (!seen_.contains(f.path)) {
        report_.AddError(
            f.path,
            0,
            "",
            "is listed in the manifest but missing from the bundle");
      }
      if ((f.path.starts_with(kRgbDir) || f.path.starts_with(kDepthDir)) &&
          !referenced_.contains(f.path)) {
        report_.AddWarning(f.path, 0, "", "is not referenced by frames.csv");
      }
    }
    CollectStats();
    return stats_;
  }

  Status CheckEntry(archive_entry* entry, const std::string& name) {
    const std::string where =
        name.empty() ? "member " + std::to_string(stats_.members) : name;
    Status path_ok = ValidateMemberPath(
        name.ends_with('/') ? name.substr(0, name.size() - 1) : name);
    if (!path_ok.ok())
      return FatalError(
          InvalidArgumentError("refused tar entry: " + path_ok.message()),
          where);
    if (archive_entry_hardlink(entry) != nullptr) {
      return FatalError(InvalidArgumentError("refused tar entry: hard link"),
                        where);
    }
    const auto type = archive_entry_filetype(entry);
    if (type == AE_IFLNK)
      return FatalError(
          InvalidArgumentError("refused tar entry: symbolic link"), where);
    if (type != AE_IFREG && type != AE_IFDIR) {
      return FatalError(
          InvalidArgumentError("refused tar entry: device, fifo or socket"),
          where);
    }
    if (type == AE_IFREG) {
      if (!archive_entry_size_is_set(entry) || archive_entry_size(entry) < 0) {
        return FatalError(InvalidArgumentError("tar entry without a size"),
                          where);
      }
      const uint64_t size = static_cast<uint64_t>(archive_entry_size(entry));
      if (size > options_.limits.max_member_bytes) {
        return FatalError(ResourceExhaustedError(
                              "declared size " + std::to_string(size) +
                              " bytes exceeds the limit of " +
                              std::to_string(options_.limits.max_member_bytes)),
                          where);
      }
      if (stats_.member_bytes + size > options_.limits.max_total_bytes) {
        return FatalError(
            ResourceExhaustedError(
                "the members exceed the bundle limit of " +
                std::to_string(options_.limits.max_total_bytes) + " bytes"),
            where);
      }
    }
    return Status::Ok();
  }

  // Reads the member's bytes into `handler` (may be null), hashing them;
  // returns the digest.
  StatusOr<std::string> Stream(archive* a,
                               const std::string& name,
                               uint64_t size,
                               MemberHandler* handler) {
    storage::Sha256 hash;
    std::vector<char> buf(1 << 16);
    uint64_t total = 0;
    while (true) {
      const la_ssize_t n = archive_read_data(a, buf.data(), buf.size());
      if (n < 0) {
        return FatalError(
            DataLossError(std::string("corrupt or truncated member data: ") +
                          archive_error_string(a)),
            name);
      }
      if (n == 0) break;
      total += static_cast<uint64_t>(n);
      // libarchive stops at the header's size for tar; this guards against a
      // reader that does not.
      if (total > size)
        return FatalError(
            DataLossError("member is longer than its tar header says"), name);
      hash.Update(buf.data(), static_cast<size_t>(n));
      if (handler != nullptr)
        handler->Feed(std::string_view(buf.data(), static_cast<size_t>(n)));
    }
    if (total != size)
      return FatalError(DataLossError("member is truncated"), name);
    stats_.member_bytes += total;
    return hash.FinalHex();
  }

  Status ReadManifest(archive* a, uint64_t size) {
    const std::string file(kManifestMember);
    if (size > options_.limits.max_manifest_bytes) {
      return FatalError(
          ResourceExhaustedError(
              "manifest.json is larger than " +
              std::to_string(options_.limits.max_manifest_bytes) + " bytes"),
          file);
    }
    struct Collect : MemberHandler {
      std::string text;
      void Feed(std::string_view c) override { text.append(c); }
      Status Finish() override { return Status::Ok(); }
    } collect;
    collect.text.reserve(size);
    RFS_ASSIGN_OR_RETURN(std::string digest, Stream(a, file, size, &collect));
    (void)digest;
    auto manifest = ParseManifest(collect.text, report_);
    if (!manifest.ok()) return manifest.status();
    manifest_ = std::move(*manifest);
    uint64_t declared_total = 0;
    for (const auto& f : manifest_.files) {
      if (!IsKnownMember(f.path)) {
        report_.AddError(
            file,
            0,
            "files",
            "'" + f.path + "' is not a member that bundle format v1 defines");
      }
      if (f.size_bytes > options_.limits.max_member_bytes) {
        return FatalError(
            ResourceExhaustedError(
                "'" + f.path + "' declares " + std::to_string(f.size_bytes) +
                " bytes, past the limit of " +
                std::to_string(options_.limits.max_member_bytes)),
            file);
      }
      declared_total += f.size_bytes;
    }
    if (static_cast<int64_t>(manifest_.files.size()) + 1 >
        options_.limits.max_members) {
      return FatalError(
          ResourceExhaustedError("the manifest lists more than " +
                                 std::to_string(options_.limits.max_members) +
                                 " members"),
          file);
    }
    if (declared_total > options_.limits.max_total_bytes) {
      return FatalError(
          ResourceExhaustedError(
              "the manifest declares " + std::to_string(declared_total) +
              " bytes, past the limit of " +
              std::to_string(options_.limits.max_total_bytes)),
          file);
    }
    return sink_.OnManifest(manifest_);
  }

  std::filesystem::path NewSpoolFile() {
    if (options_.spool_dir.empty()) return {};
    return options_.spool_dir / ("blob-" + std::to_string(rng_()) + "-" +
                                 std::to_string(spool_count_++));
  }

  Status ReadMember(archive* a, const std::string& name, uint64_t size) {
    if (!seen_.insert(name).second) {
      report_.AddError(name, 0, "", "appears twice in the tar");
      RFS_ASSIGN_OR_RETURN(std::string ignored, Stream(a, name, size, nullptr));
      (void)ignored;
      return Status::Ok();
    }
    const ManifestFile* declared = manifest_.FindFile(name);
    if (declared == nullptr) {
      report_.AddError(
          name, 0, "", "is in the tar but not listed in the manifest");
      RFS_ASSIGN_OR_RETURN(std::string ignored, Stream(a, name, size, nullptr));
      (void)ignored;
      return Status::Ok();
    }
    if (declared->size_bytes != size) {
      report_.AddStatus(name,
                        0,
                        DataLossError("size is " + std::to_string(size) +
                                      " bytes, the manifest says " +
                                      std::to_string(declared->size_bytes)));
      RFS_ASSIGN_OR_RETURN(std::string ignored, Stream(a, name, size, nullptr));
      (void)ignored;
      return Status::Ok();
    }
    std::unique_ptr<MemberHandler> handler = MakeHandler(name);
    RFS_ASSIGN_OR_RETURN(std::string digest,
                         Stream(a, name, size, handler.get()));
    if (digest != declared->sha256) {
      report_.AddStatus(
          name,
          0,
          DataLossError("SHA-256 is " + digest + ", the manifest says " +
                        declared->sha256));
      handler->Abandon();
      return Status::Ok();
    }
    if (auto* blob = dynamic_cast<BlobMember*>(handler.get()))
      blob->set_verified(digest, size);
    Status s = handler->Finish();
    if (!s.ok()) return FatalError(s, name);
    return Status::Ok();
  }

  // Members the format defines: landmarks.json, the streams' CSV files and
  // the images.
  bool IsKnownMember(std::string_view path) const {
    if (path == kLandmarksMember) return true;
    for (const StreamEntry& s : streams_) {
      if (path == s.member) return true;
    }
    return (path.starts_with(kRgbDir) && path.size() > kRgbDir.size()) ||
           (path.starts_with(kDepthDir) && path.size() > kDepthDir.size());
  }

  std::unique_ptr<MemberHandler> MakeHandler(const std::string& name) {
    for (size_t i = 0; i < streams_.size(); ++i) {
      if (name != streams_[i].member) continue;
      const StreamContext context{options_.limits.max_csv_line_bytes,
                                  options_.batch_size,
                                  &report_,
                                  &sink_,
                                  &manifest_,
                                  &referenced_};
      auto reader = streams_[i].make(context);
      StreamReader* raw = reader.get();
      stream_readers_[i] = std::move(reader);
      return std::make_unique<Forward>(raw);
    }
    if (name == kLandmarksMember) {
      landmarks_ = std::make_unique<LandmarksMember>(report_, sink_);
      return std::make_unique<Forward>(landmarks_.get());
    }
    return std::make_unique<BlobMember>(name, NewSpoolFile(), sink_);
  }

  // Stream handlers outlive their member so their counts reach the stats; the
  // reader owns them.
  struct Forward : MemberHandler {
    explicit Forward(MemberHandler* t) : target(t) {}
    void Feed(std::string_view c) override { target->Feed(c); }
    Status Finish() override { return target->Finish(); }
    void Abandon() override { target->Abandon(); }
    MemberHandler* target;
  };

  void Span(const std::optional<Time>& first, const std::optional<Time>& last) {
    if (first && (!stats_.first_time || *first < *stats_.first_time))
      stats_.first_time = first;
    if (last && (!stats_.last_time || *last > *stats_.last_time))
      stats_.last_time = last;
  }

  void CollectStats() {
    bool have_distance = false;
    for (const auto& reader : stream_readers_) {
      if (reader == nullptr) continue;
      StreamStats s = reader->stats();
      Span(s.first_time, s.last_time);
      if (s.distance_m && !have_distance) {
        stats_.distance_m = *s.distance_m;
        have_distance = true;
      }
      stats_.streams.push_back(s);
    }
    if (landmarks_) stats_.landmarks = landmarks_->count;
  }

  const BundleReaderOptions& options_;
  std::span<const StreamEntry> streams_;
  BundleSink& sink_;
  ValidationReport& report_;
  BundleStats stats_;
  Manifest manifest_;
  std::set<std::string> seen_;
  std::set<std::string> referenced_;
  // One slot per stream entry, filled when its member is read.
  std::vector<std::unique_ptr<StreamReader>> stream_readers_ =
      std::vector<std::unique_ptr<StreamReader>>(streams_.size());
  std::unique_ptr<LandmarksMember> landmarks_;
  std::mt19937_64 rng_{std::random_device{}()};
  int64_t spool_count_ = 0;
};

}  // namespace

StatusOr<BundleStats> ReadBundleWith(const std::filesystem::path& bundle,
                                     const BundleReaderOptions& options,
                                     std::span<const StreamEntry> streams,
                                     BundleSink& sink,
                                     ValidationReport& report) {
  Reader reader(options, streams, sink, report);
  return reader.Run(bundle);
}

StatusOr<BundleStats> ReadBundle(const std::filesystem::path& bundle,
                                 const BundleReaderOptions& options,
                                 BundleSink& sink,
                                 ValidationReport& report) {
  return ReadBundleOf<streams::BuiltinStreams>(bundle, options, sink, report);
}

const StreamStats* BundleStats::Find(std::string_view name) const {
  for (const StreamStats& s : streams) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

Status MemorySinkBase::OnManifest(const Manifest& m) {
  manifest = m;
  return Status::Ok();
}

Status MemorySinkBase::OnLandmarks(std::span<const LandmarkEntry> l) {
  landmarks.assign(l.begin(), l.end());
  return Status::Ok();
}

Status MemorySinkBase::OnBlob(const std::string& member,
                              const std::string& sha256,
                              uint64_t size_bytes,
                              const std::filesystem::path& spooled_file) {
  Blob b{member, sha256, size_bytes, {}};
  if (!spooled_file.empty()) {
    std::ifstream in(spooled_file, std::ios::binary);
    b.bytes.assign(std::istreambuf_iterator<char>(in),
                   std::istreambuf_iterator<char>());
  }
  blobs.push_back(std::move(b));
  return Status::Ok();
}

}  // namespace rfs::ingest
