#include "ingest/ingest.h"

#include <concepts>
#include <optional>
#include <vector>

#include "core/qr_landmark.h"
#include "core/streams.h"
#include "storage/sha256.h"

namespace rfs::ingest {
namespace {

using storage::StoredLandmark;
using storage::SurveyRecord;
using storage::SurveyStore;
using storage::Transaction;

// Reading stops with this when the survey id is already stored: the rest of the
// bundle need not be parsed to decide between a no-op and a conflict.
constexpr std::string_view kAlreadyStored = "survey already stored";

// Appends stream S's batches to the store under the survey being written.
// Frames become the store's rows naming the frame store's objects.
template <streams::Stream S>
class StoreStream : public StreamSink<S> {
 public:
  StoreStream(SurveyStore& store, const int64_t& key, const Manifest& manifest)
      : store_(store), key_(key), manifest_(manifest) {}

  Status OnRecords(const RecordBatch<S>& batch) override {
    if constexpr (std::same_as<S, streams::Frames>) {
      RFS_ASSIGN_OR_RETURN(std::vector<StoredFrame> rows, ToStored(batch));
      return store_.Append<S>(key_, rows);
    } else {
      return store_.Append<S>(key_, batch.records);
    }
  }

 private:
  StatusOr<std::vector<StoredFrame>> ToStored(
      const RecordBatch<streams::Frames>& batch) const {
    std::vector<StoredFrame> rows;
    rows.reserve(batch.records.size());
    for (size_t i = 0; i < batch.records.size(); ++i) {
      const RgbdFrameRef& f = batch.records[i];
      // The reader checked that both members are listed; their hashes are the
      // store's keys.
      const ManifestFile* rgb = manifest_.FindFile(f.rgb_ref);
      const ManifestFile* depth = manifest_.FindFile(f.depth_ref);
      if (rgb == nullptr || depth == nullptr)
        return InternalError("frame member missing from the manifest");
      rows.push_back({batch.first_index + static_cast<int64_t>(i),
                      f.t,
                      rgb->sha256,
                      depth->sha256,
                      f.rgb_ref,
                      f.depth_ref});
    }
    return rows;
  }

  SurveyStore& store_;
  const int64_t& key_;
  const Manifest& manifest_;
};

template <typename List>
class StoreStreams;
template <streams::Stream... S>
class StoreStreams<streams::StreamList<S...>> : public StoreStream<S>... {
 public:
  StoreStreams(SurveyStore& store, const int64_t& key, const Manifest& manifest)
      : StoreStream<S>(store, key, manifest)... {}
};

// Writes a bundle's content into storage as the reader delivers it, inside one
// transaction.
class StorageSink final : public BundleSink,
                          public StoreStreams<streams::BuiltinStreams> {
 public:
  StorageSink(storage::Database& db, storage::FrameStore& frames)
      : StoreStreams(store_, key_, manifest_),
        db_(db),
        store_(db),
        frames_(frames) {}

  ~StorageSink() override {
    if (!committed_) {
      RemoveNewBlobs();
      (void)frames_.EndBatch();
    }
  }

  Status OnManifest(const Manifest& m) override {
    manifest_ = m;
    RFS_ASSIGN_OR_RETURN(existing_, store_.Find(m.survey_id));
    if (existing_) return AlreadyExistsError(std::string(kAlreadyStored));
    RFS_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(db_));
    tx_.emplace(std::move(tx));
    frames_.BeginBatch();
    // The manifest's JSON is written once, with the summary at the end.
    SurveyRecord r;
    r.id = m.survey_id;
    r.robot_id = m.robot_id;
    r.building = m.building;
    r.floor = m.floor;
    r.start_time = m.start_time;
    RFS_ASSIGN_OR_RETURN(key_, store_.InsertSurvey(r));
    return Status::Ok();
  }
  Status OnLandmarks(std::span<const LandmarkEntry> entries) override {
    std::vector<StoredLandmark> rows;
    for (const auto& e : entries) {
      RFS_ASSIGN_OR_RETURN(QrLandmark l, ParseQrLandmark(e.text));
      rows.push_back({l.id, e.text, l.x_m, l.y_m, l.theta_rad, e.size_m});
    }
    return store_.AppendLandmarks(key_, rows);
  }
  Status OnBlob(const std::string& member,
                const std::string& sha256,
                uint64_t /*size_bytes*/,
                const std::filesystem::path& spooled_file) override {
    RFS_ASSIGN_OR_RETURN(bool added,
                         frames_.PutFile(sha256, spooled_file, /*move=*/true));
    if (added) new_blobs_.push_back(sha256);
    (void)member;
    return Status::Ok();
  }

  // Fills the survey's summary and commits.
  StatusOr<SurveyRecord> Commit(const BundleStats& stats, Time now) {
    if (!tx_) return InternalError("no transaction to commit");
    SurveyRecord r;
    r.id = manifest_.survey_id;
    r.bundle_sha256 = stats.bundle_sha256;
    r.manifest_json = ManifestToJson(manifest_);
    r.robot_id = manifest_.robot_id;
    r.building = manifest_.building;
    r.floor = manifest_.floor;
    r.start_time = manifest_.start_time;
    r.end_time = stats.last_time.value_or(manifest_.start_time);
    r.duration_s = stats.duration_s();
    r.frame_count = stats.Of<streams::Frames>().records;
    r.odometry_count = stats.Of<streams::Odometry>().records +
                       stats.Of<streams::OdometryPoses>().records;
    r.wifi_scan_count = stats.Of<streams::Wifi>().records;
    r.distinct_bssids = stats.Of<streams::Wifi>().distinct;
    r.landmark_count = stats.landmarks;
    r.scan_count = stats.Of<streams::Scans>().records;
    r.distance_m = stats.distance_m;
    r.has_groundtruth = stats.Of<streams::GroundTruth>().records > 0;
    r.bundle_bytes = static_cast<int64_t>(stats.bundle_bytes);
    r.ingested_at = now;
    RFS_RETURN_IF_ERROR(store_.UpdateSurvey(key_, r));
    // The images must be durable before the survey that refers to them is.
    RFS_RETURN_IF_ERROR(frames_.EndBatch());
    RFS_RETURN_IF_ERROR(tx_->Commit());
    committed_ = true;
    return r;
  }

  const std::optional<SurveyRecord>& existing() const { return existing_; }

 private:
  void RemoveNewBlobs() {
    // Objects this ingest added are referenced by nothing stored: the
    // transaction that would have referenced them did not commit.
    for (const auto& sha : new_blobs_) (void)frames_.Remove(sha);
    new_blobs_.clear();
  }

  storage::Database& db_;
  SurveyStore store_;
  storage::FrameStore& frames_;
  Manifest manifest_;
  std::optional<SurveyRecord> existing_;
  std::optional<Transaction> tx_;
  int64_t key_ = 0;
  std::vector<std::string> new_blobs_;
  bool committed_ = false;
};

}  // namespace

StatusOr<IngestResult> IngestBundle(const std::filesystem::path& bundle,
                                    storage::Database& db,
                                    storage::FrameStore& frames,
                                    const IngestOptions& options,
                                    ValidationReport& report) {
  BundleReaderOptions reader_options;
  reader_options.limits = options.limits;
  reader_options.spool_dir = options.spool_dir;
  StorageSink sink(db, frames);
  auto stats = ReadBundle(bundle, reader_options, sink, report);

  if (sink.existing()) {
    // Same id: a no-op for the same bytes, a conflict for other bytes.
    RFS_ASSIGN_OR_RETURN(std::string sha, storage::Sha256OfFile(bundle));
    const SurveyRecord& existing = *sink.existing();
    if (sha != existing.bundle_sha256) {
      Status conflict = AlreadyExistsError(
          "survey '" + existing.id.value() +
          "' is already stored from another bundle (SHA-256 " +
          existing.bundle_sha256 + "); this bundle's SHA-256 is " + sha);
      report.AddError("manifest.json", 0, "survey_id", conflict.message());
      return conflict;
    }
    IngestResult result;
    result.survey = existing;
    result.already_present = true;
    result.stats.bundle_sha256 = sha;
    return result;
  }
  if (!stats.ok()) return stats.status();
  if (!report.ok()) return report.ToStatus();
  RFS_ASSIGN_OR_RETURN(SurveyRecord record, sink.Commit(*stats, options.now));
  return IngestResult{std::move(record), std::move(*stats), false};
}

}  // namespace rfs::ingest
