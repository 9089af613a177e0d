#ifndef RFS_STORAGE_SURVEY_STORE_H_
#define RFS_STORAGE_SURVEY_STORE_H_

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/ids.h"
#include "core/records.h"
#include "core/status.h"
#include "core/streams.h"
#include "core/time.h"
#include "storage/database.h"
#include "storage/stream_tables.h"

namespace rfs::storage {

// One row of the `surveys` table: what the manifest says and a summary of the
// streams, so that listing surveys never reads the streams.
struct SurveyRecord {
  SurveyId id;
  std::string bundle_sha256;  // Of the bundle file as uploaded.
  std::string manifest_json;  // The bundle's manifest.json, verbatim.
  std::string robot_id;
  std::string building;
  std::string floor;
  Time start_time;
  Time end_time;
  double duration_s = 0;
  int64_t frame_count = 0;
  int64_t odometry_count = 0;
  int64_t wifi_scan_count = 0;
  int64_t distinct_bssids = 0;
  int64_t landmark_count = 0;
  int64_t scan_count = 0;
  double distance_m = 0;  // Path length from wheel odometry.
  bool has_groundtruth = false;
  int64_t bundle_bytes = 0;
  Time ingested_at;  // Set by the caller (the ingest's clock), not here.
  friend bool operator==(const SurveyRecord&, const SurveyRecord&) = default;
};

// A QR landmark of the survey's registry: its text and the pose that text
// encodes, in the building frame.
struct StoredLandmark {
  LandmarkId id;
  std::string text;  // "i001 x4.6 y0.6 t-90"
  double x_m = 0;
  double y_m = 0;
  double theta_rad = 0;
  std::optional<double> size_m;  // Side of the printed code, when known.
  friend bool operator==(const StoredLandmark&,
                         const StoredLandmark&) = default;
};

// Closed time interval [from, to]; the default covers all time.
struct TimeRange {
  Time from = Time::FromNs(std::numeric_limits<int64_t>::min());
  Time to = Time::FromNs(std::numeric_limits<int64_t>::max());
};

// How many rows each stream's tables hold for one survey, straight from the
// tables: what the ingest puts into SurveyRecord's summary after the streams
// are in. Keys are the SQL tables (a grouped stream's item table too, and
// its distinct item keys as the stream declares them: "distinct_bssids").
struct StreamCounts {
  std::map<std::string, int64_t, std::less<>> rows;
  int64_t landmarks = 0;
  // The count under `key`, 0 when there is none.
  int64_t Of(std::string_view key) const {
    auto it = rows.find(key);
    return it == rows.end() ? 0 : it->second;
  }
  friend bool operator==(const StreamCounts&, const StreamCounts&) = default;
};

// What ReadStreams returns: the stored records of each stream of `List`.
template <typename List>
using StreamRecords = streams::RecordsOf<List, streams::StoredRecordOf>;

// The surveys and their sensor streams in a Database. Surveys are named by
// their SurveyId outside storage; the writers take the survey's row key
// (`survey_key`, from InsertSurvey) so that a bulk ingest does not look the id
// up per batch.
//
// Writers must run inside a Transaction the caller holds (kFailedPrecondition
// otherwise), so that one bundle goes in all or nothing and a million rows
// are one commit, not a million. Readers run in their own implicit read
// transaction (a consistent snapshot per call) or in the caller's.
//
// Holds a reference to `db`, which must outlive the store. Not thread-safe,
// like the Database.
class SurveyStore {
 public:
  explicit SurveyStore(Database& db) : db_(db) {}

  // --- Surveys --------------------------------------------------------------

  // The survey, or nullopt when there is none with this id.
  StatusOr<std::optional<SurveyRecord>> Find(const SurveyId& id);
  // The surveys made from the bundle with this SHA-256, oldest first (an
  // idempotent re-upload finds its survey here).
  StatusOr<std::vector<SurveyRecord>> FindByBundle(
      const std::string& bundle_sha256);
  // Surveys ordered by ingest time, then id. kInvalidArgument for a negative
  // limit or offset.
  StatusOr<std::vector<SurveyRecord>> List(int limit, int offset);
  // List without manifest_json (left empty): what a survey list shows, since
  // a manifest runs to hundreds of kilobytes for a survey with thousands of
  // frames (its file list).
  StatusOr<std::vector<SurveyRecord>> ListSummaries(int limit, int offset);
  StatusOr<int64_t> CountSurveys();
  // Deletes the survey and every stream row (ON DELETE CASCADE). Frame store
  // objects are not touched: they are shared by content. kNotFound when
  // absent. May run inside or outside a transaction.
  Status Delete(const SurveyId& id);

  // Inserts the survey row and returns its key for the writers below.
  // kInvalidArgument for an invalid id, kAlreadyExists when the id is taken.
  StatusOr<int64_t> InsertSurvey(const SurveyRecord& record);
  // Rewrites every column of the survey with key `survey_key` from `record`
  // (the summary is known only after the streams are in). The record's id
  // must be the row's: kNotFound otherwise.
  Status UpdateSurvey(int64_t survey_key, const SurveyRecord& record);
  // Row counts of the survey's streams: those of streams::BuiltinStreams, or
  // of another list with CountStreamsOf.
  StatusOr<StreamCounts> CountStreams(int64_t survey_key);
  template <typename List>
  StatusOr<StreamCounts> CountStreamsOf(int64_t survey_key);

  // Whether any stored frame (of any survey) refers to the frame store object
  // `sha256`, as its RGB or its depth image. An object may be removed from
  // the frame store only when this is false and no ingest that could refer
  // to it is running: objects are shared by content between surveys.
  StatusOr<bool> IsFrameObjectReferenced(const std::string& sha256);

  // --- Streams (core/streams.h) ---------------------------------------------

  // Appends stream S's records, in the given order, inside a Transaction.
  // A key that names no survey is kFailedPrecondition (foreign key), a NaN
  // value kInvalidArgument, a repeated unique column (a frame's index)
  // kAlreadyExists; errors name the table and the record's position.
  template <streams::Stream S>
  Status Append(int64_t survey_key,
                std::span<const streams::StoredRecordOf<S>> records);

  template <typename T>
  using BatchFn = std::function<Status(std::span<const T>)>;

  // Calls `fn` with the survey's records of stream S whose time is in
  // `range`, in time order (insertion order among equal times), in batches of
  // at most `batch_size` records (a grouped record, a WiFi scan, is never
  // split); memory stays bounded by one batch whatever the survey's size. A
  // batch's span is valid only during the call. An error returned by `fn`
  // stops the iteration and is returned. kNotFound for an unknown survey,
  // kInvalidArgument for batch_size 0 or range.from > range.to, kDataLoss for
  // a stored value this build cannot decode. `fn` may read from the same
  // Database but must not write to it. Ground truth goes through Rigid3d's
  // constructor, which normalises the quaternion again: coefficients may
  // differ from those appended in the last bit.
  template <streams::Stream S>
  Status ForEach(const SurveyId& id,
                 TimeRange range,
                 const BatchFn<streams::StoredRecordOf<S>>& fn,
                 size_t batch_size = 4096);

  // The survey's records of stream S in `range`, all in memory: what a
  // variant asks for by stream (`store.Read<streams::Odometry>(id)`). Same
  // errors as ForEach.
  template <streams::Stream S>
  StatusOr<std::vector<streams::StoredRecordOf<S>>> Read(const SurveyId& id,
                                                         TimeRange range = {});

  // Every stream of `List` of the survey in `range`, by stream
  // (`records.Of<streams::Frames>()`): a variant declares the streams it needs
  // as a StreamList and loads them with one call.
  template <typename List>
  StatusOr<StreamRecords<List>> ReadStreams(const SurveyId& id,
                                            TimeRange range = {});

  // kAlreadyExists when a landmark id repeats within the survey.
  Status AppendLandmarks(int64_t survey_key,
                         std::span<const StoredLandmark> landmarks);

  // The survey's landmarks ordered by id; kNotFound for an unknown survey.
  StatusOr<std::vector<StoredLandmark>> Landmarks(const SurveyId& id);

 private:
  Status RequireTransaction(std::string_view what) const;
  StatusOr<int64_t> KeyOf(const SurveyId& id);
  static Status CheckReadArguments(TimeRange range,
                                   size_t batch_size,
                                   bool has_callback);
  template <streams::GroupedStream S>
  Status ForEachGrouped(int64_t key,
                        TimeRange range,
                        const BatchFn<typename S::Record>& fn,
                        size_t batch_size);
  template <streams::Stream S>
  Status CountInto(int64_t survey_key, StreamCounts& counts);

  Database& db_;
};

// Reserving more than this up front would let a huge batch_size allocate
// memory the survey may never fill.
inline constexpr size_t kMaxBatchReserve = 1 << 16;

template <streams::Stream S>
Status SurveyStore::Append(
    int64_t survey_key, std::span<const streams::StoredRecordOf<S>> records) {
  RFS_RETURN_IF_ERROR(RequireTransaction("appending " + std::string(S::kName)));
  if (records.empty()) return Status::Ok();
  static const StreamTableSpec spec = TableSpecOf<S>();
  RFS_ASSIGN_OR_RETURN(Statement stmt, db_.Prepare(InsertRowSql(spec)));
  std::optional<Statement> item_stmt;
  if constexpr (streams::GroupedStream<S>) {
    RFS_ASSIGN_OR_RETURN(item_stmt, db_.Prepare(InsertItemSql(spec)));
  }
  for (size_t i = 0; i < records.size(); ++i) {
    const std::string where =
        std::string(S::kTable) + "[" + std::to_string(i) + "]";
    Status s = stmt.Bind(1, survey_key);
    [[maybe_unused]] int64_t parent = 0;
    if constexpr (streams::GroupedStream<S>) {
      if (s.ok()) s = stmt.Bind(2, records[i].t.ns());
      // The record's key, for its items (InsertRowSql returns it).
      StatusOr<int64_t> key = s.ok() ? stmt.RunReturningInt64() : s;
      if (key.ok()) parent = *key;
      s = key.status();
    } else {
      using Form = streams::StoredFormOf<S>;
      if (s.ok()) s = BindRow(stmt, 2, Form::ToRow(records[i]));
      if (s.ok()) s = stmt.Run();
    }
    stmt.Reset();
    if (!s.ok()) return s.WithContext(where);
    if constexpr (streams::GroupedStream<S>) {
      const auto& items = S::Items(records[i]);
      for (size_t j = 0; j < items.size(); ++j) {
        s = item_stmt->Bind(1, parent);
        if (s.ok())
          s = BindRow(*item_stmt, 2, S::ToRow(records[i].t, items[j]), 1);
        if (s.ok()) s = item_stmt->Run();
        item_stmt->Reset();
        if (!s.ok()) {
          return s.WithContext(where + "." + std::string(S::kItemTable) + "[" +
                               std::to_string(j) + "]");
        }
      }
    }
  }
  return Status::Ok();
}

template <streams::Stream S>
Status SurveyStore::ForEach(const SurveyId& id,
                            TimeRange range,
                            const BatchFn<streams::StoredRecordOf<S>>& fn,
                            size_t batch_size) {
  RFS_RETURN_IF_ERROR(CheckReadArguments(range, batch_size, bool(fn)));
  RFS_ASSIGN_OR_RETURN(const int64_t key, KeyOf(id));
  if constexpr (streams::GroupedStream<S>) {
    return ForEachGrouped<S>(key, range, fn, batch_size);
  } else {
    using Form = streams::StoredFormOf<S>;
    static const std::string sql = SelectRowsSql(TableSpecOf<S>());
    RFS_ASSIGN_OR_RETURN(Statement stmt, db_.Prepare(sql));
    RFS_RETURN_IF_ERROR(stmt.BindAll(key, range.from.ns(), range.to.ns()));
    std::vector<typename Form::Record> batch;
    batch.reserve(std::min(batch_size, kMaxBatchReserve));
    while (true) {
      RFS_ASSIGN_OR_RETURN(const bool has_row, stmt.Step());
      if (!has_row) break;
      typename Form::Row row{};
      RFS_RETURN_IF_ERROR(ReadRow(stmt, 0, row));
      if constexpr (requires { S::CheckStored(row); }) {
        RFS_RETURN_IF_ERROR(S::CheckStored(row));
      }
      batch.push_back(Form::FromRow(std::move(row)));
      if (batch.size() == batch_size) {
        RFS_RETURN_IF_ERROR(fn(std::span<const typename Form::Record>(batch)));
        batch.clear();
      }
    }
    if (!batch.empty())
      RFS_RETURN_IF_ERROR(fn(std::span<const typename Form::Record>(batch)));
    return Status::Ok();
  }
}

// One query, so the records and their items come from one snapshot.
template <streams::GroupedStream S>
Status SurveyStore::ForEachGrouped(int64_t key,
                                   TimeRange range,
                                   const BatchFn<typename S::Record>& fn,
                                   size_t batch_size) {
  static const std::string sql = SelectRowsSql(TableSpecOf<S>());
  RFS_ASSIGN_OR_RETURN(Statement stmt, db_.Prepare(sql));
  RFS_RETURN_IF_ERROR(stmt.BindAll(key, range.from.ns(), range.to.ns()));
  std::vector<typename S::Record> batch;
  batch.reserve(std::min(batch_size, kMaxBatchReserve));
  std::optional<int64_t> current;
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool has_row, stmt.Step());
    if (!has_row) break;
    const int64_t record_key = stmt.ColumnInt64(0);
    if (!current || *current != record_key) {
      // The previous record is complete: only now may a full batch go out.
      if (batch.size() == batch_size) {
        RFS_RETURN_IF_ERROR(fn(std::span<const typename S::Record>(batch)));
        batch.clear();
      }
      batch.push_back(
          typename S::Record{Time::FromNs(stmt.ColumnInt64(1)), {}});
      current = record_key;
    }
    if (stmt.ColumnIsNull(2)) continue;
    typename S::Row row{};
    RFS_RETURN_IF_ERROR(ReadRow(stmt, 3, row, 1));
    S::Items(batch.back()).push_back(S::ItemFromRow(std::move(row)));
  }
  if (!batch.empty())
    RFS_RETURN_IF_ERROR(fn(std::span<const typename S::Record>(batch)));
  return Status::Ok();
}

template <streams::Stream S>
StatusOr<std::vector<streams::StoredRecordOf<S>>> SurveyStore::Read(
    const SurveyId& id, TimeRange range) {
  std::vector<streams::StoredRecordOf<S>> out;
  RFS_RETURN_IF_ERROR(ForEach<S>(
      id, range, [&out](std::span<const streams::StoredRecordOf<S>> batch) {
        out.insert(out.end(), batch.begin(), batch.end());
        return Status::Ok();
      }));
  return out;
}

template <typename List>
StatusOr<StreamRecords<List>> SurveyStore::ReadStreams(const SurveyId& id,
                                                       TimeRange range) {
  StreamRecords<List> out;
  RFS_RETURN_IF_ERROR(List::ForEach([&](auto stream) -> Status {
    using S = decltype(stream);
    RFS_ASSIGN_OR_RETURN(out.template Of<S>(), Read<S>(id, range));
    return Status::Ok();
  }));
  return out;
}

template <streams::Stream S>
Status SurveyStore::CountInto(int64_t survey_key, StreamCounts& counts) {
  const std::string table(S::kTable);
  RFS_ASSIGN_OR_RETURN(
      counts.rows[table],
      db_.QueryInt64("SELECT COUNT(*) FROM " + table +
                     " WHERE survey = " + std::to_string(survey_key)));
  if constexpr (streams::GroupedStream<S>) {
    const std::string join =
        " FROM " + std::string(S::kItemTable) + " r JOIN " + table +
        " s ON r." + std::string(S::kItemParent) +
        " = s.key WHERE s.survey = " + std::to_string(survey_key);
    RFS_ASSIGN_OR_RETURN(counts.rows[std::string(S::kItemTable)],
                         db_.QueryInt64("SELECT COUNT(*)" + join));
    if constexpr (requires { S::kDistinctCount; }) {
      RFS_ASSIGN_OR_RETURN(
          counts.rows[std::string(S::kDistinctCount.name)],
          db_.QueryInt64("SELECT COUNT(DISTINCT r." +
                         std::string(S::kDistinctCount.column) + ")" + join));
    }
  }
  return Status::Ok();
}

template <typename List>
StatusOr<StreamCounts> SurveyStore::CountStreamsOf(int64_t survey_key) {
  RFS_ASSIGN_OR_RETURN(
      const int64_t exists,
      db_.QueryInt64("SELECT COUNT(*) FROM surveys WHERE key = " +
                     std::to_string(survey_key)));
  if (exists == 0)
    return NotFoundError("no survey with key " + std::to_string(survey_key));
  StreamCounts counts;
  RFS_RETURN_IF_ERROR(List::ForEach([&](auto stream) {
    return CountInto<decltype(stream)>(survey_key, counts);
  }));
  RFS_ASSIGN_OR_RETURN(
      counts.landmarks,
      db_.QueryInt64("SELECT COUNT(*) FROM landmarks WHERE survey = " +
                     std::to_string(survey_key)));
  return counts;
}

}  // namespace rfs::storage

#endif  // RFS_STORAGE_SURVEY_STORE_H_
