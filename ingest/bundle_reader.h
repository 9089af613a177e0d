#ifndef RFS_INGEST_BUNDLE_READER_H_
#define RFS_INGEST_BUNDLE_READER_H_

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "core/records.h"
#include "core/status.h"
#include "core/streams.h"
#include "ingest/bundle_format.h"
#include "ingest/bundle_sink.h"
#include "ingest/manifest.h"
#include "ingest/stream_reader.h"
#include "ingest/validation.h"

namespace rfs::ingest {

// Bounds on what a bundle may hold, so a hostile or broken upload cannot
// exhaust memory or disk.
struct BundleLimits {
  int64_t max_members = 200'000;             // Tar entries, manifest included.
  uint64_t max_member_bytes = 256ull << 20;  // One member, declared or real.
  uint64_t max_total_bytes = 64ull << 30;    // All members, uncompressed.
  uint64_t max_manifest_bytes = 8ull
                                << 20;  // manifest.json and landmarks.json.
  size_t max_csv_line_bytes =
      1 << 20;  // One CSV row (a scan row is the longest).
};

struct BundleReaderOptions {
  BundleLimits limits;
  // Where image members are spooled (verified against the manifest) before
  // OnBlob hands them to the sink. Empty: images are hashed and checked, then
  // dropped (validation without storage).
  std::filesystem::path spool_dir;
  // Records per sink call.
  size_t batch_size = 4096;
};

// What a bundle holds, computed while reading.
struct BundleStats {
  bool compressed = false;
  uint64_t bundle_bytes = 0;  // The file as stored (compressed if it is).
  // SHA-256 of the bundle file's bytes, computed in the same pass (the upload's
  // checksum and the survey's idempotency key). Empty when the read stopped
  // early.
  std::string bundle_sha256;
  uint64_t member_bytes = 0;  // Uncompressed, all members.
  int64_t members = 0;
  // The streams the bundle holds, in the order of the reader's stream list.
  std::vector<StreamStats> streams;
  int64_t landmarks = 0;
  std::optional<Time> first_time;  // Over every time-stamped record.
  std::optional<Time> last_time;
  // The distance of the first stream in the list that measures one: the
  // encoder (last minus first sample) or, without an encoder, the odometry
  // poses' path.
  double distance_m = 0;

  // The stats of stream `name`, or null when the bundle does not hold it.
  const StreamStats* Find(std::string_view name) const;
  // The stats of stream S; zero counts when the bundle does not hold it.
  template <streams::StreamTraits S>
  StreamStats Of() const {
    const StreamStats* found = Find(S::kName);
    return found != nullptr ? *found : StreamStats{.name = S::kName};
  }

  double duration_s() const {
    return first_time && last_time ? (*last_time - *first_time).seconds() : 0.0;
  }
};

// Reads and validates a bundle (a tar, optionally zstd-compressed) as a stream:
// it never holds a whole bundle or member in memory. Checks the member list
// against the manifest (size, SHA-256, nothing missing or extra), every CSV row
// (columns, numbers, NaN/Inf, ranges, monotonic time, frame references), and
// refuses absolute paths, "..", links, devices, too many members and sizes past
// the limits, compressed or not. Problems go into `report` with
// file:line:field; the read goes on past row errors so that all of them are
// reported, and stops at structural ones (corrupt tar, a limit hit). Returns
// the stats when the bundle was read to its end (the report says whether it is
// valid), or the fatal error that stopped it (also in the report).
// The streams are those of bundle format v1 (streams::BuiltinStreams);
// ReadBundleOf reads another list's, ReadBundleWith any entries'.
StatusOr<BundleStats> ReadBundle(const std::filesystem::path& bundle,
                                 const BundleReaderOptions& options,
                                 BundleSink& sink,
                                 ValidationReport& report);
StatusOr<BundleStats> ReadBundleWith(const std::filesystem::path& bundle,
                                     const BundleReaderOptions& options,
                                     std::span<const StreamEntry> streams,
                                     BundleSink& sink,
                                     ValidationReport& report);
template <typename List>
StatusOr<BundleStats> ReadBundleOf(const std::filesystem::path& bundle,
                                   const BundleReaderOptions& options,
                                   BundleSink& sink,
                                   ValidationReport& report) {
  static constexpr auto kEntries = StreamEntries<List>();
  return ReadBundleWith(bundle, options, kEntries, sink, report);
}

// The non-stream part of MemorySinkOf.
class MemorySinkBase : public BundleSink {
 public:
  Status OnManifest(const Manifest& m) override;
  Status OnLandmarks(std::span<const LandmarkEntry> l) override;
  Status OnBlob(const std::string& member,
                const std::string& sha256,
                uint64_t size_bytes,
                const std::filesystem::path& spooled_file) override;

  Manifest manifest;
  std::vector<LandmarkEntry> landmarks;
  struct Blob {
    std::string member;
    std::string sha256;
    uint64_t size_bytes = 0;
    std::string bytes;  // Read from the spooled file when there was one.
  };
  std::vector<Blob> blobs;
};

// Keeps stream S's records in memory.
template <streams::Stream S>
class MemoryStream : public StreamSink<S> {
 public:
  Status OnRecords(const RecordBatch<S>& batch) override {
    if (batch.first_index != static_cast<int64_t>(records_.size()))
      return InternalError(std::string(S::kName) + " batches out of order");
    records_.insert(records_.end(), batch.records.begin(), batch.records.end());
    return Status::Ok();
  }

  std::vector<typename S::Record>& records() { return records_; }
  const std::vector<typename S::Record>& records() const { return records_; }

 private:
  std::vector<typename S::Record> records_;
};

// A sink that keeps everything in memory: for tests and small bundles only.
// Of<S>() is stream S's records in order.
template <typename List>
class MemorySinkOf;
template <streams::Stream... S>
class MemorySinkOf<streams::StreamList<S...>> : public MemorySinkBase,
                                                public MemoryStream<S>... {
 public:
  template <streams::Stream T>
  std::vector<typename T::Record>& Of() {
    return static_cast<MemoryStream<T>&>(*this).records();
  }
  template <streams::Stream T>
  const std::vector<typename T::Record>& Of() const {
    return static_cast<const MemoryStream<T>&>(*this).records();
  }
};

using MemorySink = MemorySinkOf<streams::BuiltinStreams>;

}  // namespace rfs::ingest

#endif  // RFS_INGEST_BUNDLE_READER_H_
