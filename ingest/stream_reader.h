#ifndef RFS_INGEST_STREAM_READER_H_
#define RFS_INGEST_STREAM_READER_H_

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <unordered_set>
#include <vector>

#include "core/stream_traits.h"
#include "ingest/bundle_sink.h"
#include "ingest/internal/csv.h"
#include "ingest/internal/stream_rows.h"
#include "ingest/manifest.h"
#include "ingest/validation.h"

namespace rfs::ingest {

// What one stream of a bundle held.
struct StreamStats {
  std::string_view name;  // The stream's name (core/streams.h).
  int64_t rows = 0;       // CSV rows that passed.
  int64_t records = 0;    // Records made of them (a WiFi scan groups rows).
  int64_t distinct = 0;   // Distinct item keys (access points), if any.
  // The distance the stream measures (encoder, odometry poses), if it does.
  std::optional<double> distance_m;
  std::optional<Time> first_time;
  std::optional<Time> last_time;
};

// Receives one member's bytes.
class MemberHandler {
 public:
  virtual ~MemberHandler() = default;
  virtual void Feed(std::string_view chunk) = 0;
  // Called after the last chunk when the member's checksum matched.
  virtual Status Finish() = 0;
  // Called instead of Finish when the member was bad (its content must not
  // reach the sink).
  virtual void Abandon() {}
};

// What a stream's reader needs from the bundle reader; all outlive it.
struct StreamContext {
  size_t max_line_bytes = 0;
  size_t batch_size = 0;
  ValidationReport* report = nullptr;
  BundleSink* sink = nullptr;
  const Manifest* manifest = nullptr;
  // Members that frames.csv-like columns name, so unreferenced images warn.
  std::set<std::string>* referenced = nullptr;
};

class StreamReader : public MemberHandler {
 public:
  virtual StreamStats stats() const = 0;
};

// Reads one stream's CSV member: splits rows, checks the header, the column
// count, every field (its codec and bounds), the row's own rules, time order
// and the rules between rows; batches the records into the sink. Problems
// go into the report as file:line:field and the read goes on.
template <streams::Stream S>
class CsvStreamReader final : public StreamReader {
 public:
  using Record = typename S::Record;
  using Row = typename S::Row;

  explicit CsvStreamReader(const StreamContext& context)
      : context_(context),
        file_(S::kMember),
        splitter_(context.max_line_bytes,
                  [this](int64_t line, const std::vector<std::string_view>& f) {
                    OnLine(line, f);
                  }) {
    stats_.name = S::kName;
    if constexpr (
        requires(const Record& r) { S::CumulativeDistanceM(r); } ||
        requires(const Record& r) { S::DistanceM(r, r); }) {
      stats_.distance_m = 0.0;
    }
  }

  void Feed(std::string_view chunk) override {
    if (sink_error_.ok() && !splitter_.Feed(chunk)) ReportSplitError();
  }

  Status Finish() override {
    if (!splitter_.Finish()) ReportSplitError();
    if (!saw_header_ && !split_failed_)
      Error(0, "", "is empty: the header line is missing");
    if constexpr (streams::GroupedStream<S>) {
      if (pending_) EmitRecord(*std::exchange(pending_, std::nullopt));
    }
    if (sink_error_.ok()) Flush();
    return sink_error_;
  }

  StreamStats stats() const override {
    StreamStats s = stats_;
    s.distinct = static_cast<int64_t>(distinct_.size());
    return s;
  }

 private:
  void Error(int64_t line, std::string_view field, const std::string& message) {
    context_.report->AddError(file_, line, std::string(field), message);
  }

  void ReportSplitError() {
    if (split_failed_) return;
    split_failed_ = true;
    Error(splitter_.line() + 1, "", *splitter_.error());
  }

  void OnLine(int64_t line, const std::vector<std::string_view>& fields) {
    if (!saw_header_) return CheckHeader(line, fields);
    if (header_bad_) return;
    if (fields.size() != std::tuple_size_v<Row>) {
      return Error(line,
                   "",
                   "has " + std::to_string(fields.size()) +
                       " columns, expected " +
                       std::to_string(std::tuple_size_v<Row>));
    }
    Row row{};
    const auto report = [&](const streams::FieldError& e) {
      Error(line, e.field, e.message);
    };
    if (!internal::ParseRow<S>(fields, row, report)) return;
    if (!CheckMembers(line, row)) return;
    if (!InOrder(line, row)) return;
    AcceptRow(line, std::move(row));
  }

  void CheckHeader(int64_t line, const std::vector<std::string_view>& fields) {
    saw_header_ = true;
    if (fields == internal::ColumnNames<S>()) return;
    std::string got;
    for (size_t i = 0; i < fields.size(); ++i)
      got += (i ? "," : "") + std::string(fields[i]);
    Error(
        line,
        "",
        "header is '" + got + "', expected '" + internal::HeaderOf<S>() + "'");
    header_bad_ = true;
  }

  // Text columns that name bundle members: under their folder and listed in
  // the manifest.
  bool CheckMembers(int64_t line, const Row& row) {
    bool ok = true;
    auto check = [&]<size_t I>() {
      const auto& column = std::get<I>(S::kColumns);
      if constexpr (std::same_as<std::tuple_element_t<I, Row>, std::string>) {
        if (column.member_dir.empty()) return;
        const std::string& path = std::get<I>(row);
        if (!path.starts_with(column.member_dir)) {
          Error(
              line,
              column.name,
              "'" + path + "' must be under " + std::string(column.member_dir));
          ok = false;
        } else if (context_.manifest->FindFile(path) == nullptr) {
          Error(line,
                column.name,
                "'" + path + "' is not a member of the bundle");
          ok = false;
        } else {
          context_.referenced->insert(path);
        }
      }
    };
    [&]<size_t... I>(std::index_sequence<I...>) {
      (check.template operator()<I>(), ...);
    }
    (std::make_index_sequence<std::tuple_size_v<Row>>());
    return ok;
  }

  // Time order, then the stream's rule between consecutive rows.
  bool InOrder(int64_t line, const Row& row) {
    const Time t = std::get<0>(row);
    const auto& last = stats_.last_time;
    if (last &&
        (t < *last || (t == *last && !streams::EqualTimesAllowed<S>()))) {
      Error(line,
            "t_ns",
            "time " + std::to_string(t.ns()) +
                " is not after the previous row's " +
                std::to_string(last->ns()));
      return false;
    }
    if constexpr (requires { S::CheckAfter(row, row); }) {
      if (previous_row_) {
        if (auto bad = S::CheckAfter(*previous_row_, row)) {
          Error(line, bad->field, bad->message);
          return false;
        }
      }
      previous_row_ = row;
    }
    if (!stats_.first_time) stats_.first_time = t;
    stats_.last_time = t;
    ++stats_.rows;
    return true;
  }

  void AcceptRow(int64_t line, Row row) {
    if constexpr (streams::GroupedStream<S>) {
      const Time t = std::get<0>(row);
      if (pending_ && pending_->t != t)
        EmitRecord(*std::exchange(pending_, std::nullopt));
      if (!pending_) pending_ = Record{t, {}};
      auto item = S::ItemFromRow(std::move(row));
      if (auto bad = S::CheckItem(*pending_, item))
        return Error(line, bad->field, bad->message);
      if constexpr (requires { S::DistinctKey(item); })
        distinct_.insert(S::DistinctKey(item));
      S::Items(*pending_).push_back(std::move(item));
    } else {
      (void)line;
      EmitRecord(S::FromRow(std::move(row)));
    }
  }

  void EmitRecord(Record r) {
    ++stats_.records;
    if constexpr (requires { S::CumulativeDistanceM(r); }) {
      if (!first_distance_m_) first_distance_m_ = S::CumulativeDistanceM(r);
      stats_.distance_m = S::CumulativeDistanceM(r) - *first_distance_m_;
    }
    if constexpr (requires { S::DistanceM(r, r); }) {
      if (previous_) *stats_.distance_m += S::DistanceM(*previous_, r);
      previous_ = r;
    }
    batch_.push_back(std::move(r));
    if (batch_.size() >= context_.batch_size) Flush();
  }

  void Flush() {
    if (batch_.empty() || !sink_error_.ok()) return;
    // A report with errors means the sink's work will be thrown away; stop
    // feeding it.
    if (context_.report->ok()) {
      sink_error_ = Deliver<S>(*context_.sink, {batch_, delivered_});
    }
    delivered_ += static_cast<int64_t>(batch_.size());
    batch_.clear();
  }

  StreamContext context_;
  std::string file_;
  internal::CsvSplitter splitter_;
  bool saw_header_ = false;
  bool header_bad_ = false;
  bool split_failed_ = false;
  StreamStats stats_;
  std::optional<Row> previous_row_;
  std::optional<Record> previous_;
  std::optional<double> first_distance_m_;
  std::optional<Record> pending_;
  std::unordered_set<uint64_t> distinct_;
  std::vector<Record> batch_;
  int64_t delivered_ = 0;
  Status sink_error_;
};

// A stream the bundle reader knows: its member and how to read it.
struct StreamEntry {
  std::string_view name;
  std::string_view member;
  std::unique_ptr<StreamReader> (*make)(const StreamContext&);
};

template <streams::Stream S>
std::unique_ptr<StreamReader> MakeStreamReader(const StreamContext& context) {
  return std::make_unique<CsvStreamReader<S>>(context);
}

// The entries of a StreamList, in its order.
template <typename List>
constexpr auto StreamEntries() {
  return []<typename... S>(streams::StreamList<S...>*) {
    return std::array<StreamEntry, sizeof...(S)>{
        StreamEntry{S::kName, S::kMember, &MakeStreamReader<S>}...};
  }(static_cast<List*>(nullptr));
}

}  // namespace rfs::ingest

#endif  // RFS_INGEST_STREAM_READER_H_
