#include "ingest/bundle_reader.h"

#include <archive.h>
#include <archive_entry.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <set>
#include <unordered_set>

#include "core/qr_landmark.h"
#include "core/text.h"
#include "ingest/internal/csv.h"
#include "storage/sha256.h"

namespace rfs::ingest {
namespace {

using internal::CsvSplitter;
using internal::ParseDoubleField;
using internal::ParseInt64Field;

// A fatal problem: stops the read. Also recorded in the report.
struct Fatal {
  Status status;
};

bool IsKnownMember(std::string_view path) {
  for (std::string_view m : {kLandmarksMember,
                             kOdometryMember,
                             kOdometryPoseMember,
                             kCommandsMember,
                             kFramesMember,
                             kWifiMember,
                             kSonarMember,
                             kWheelEncodersMember,
                             kScansMember,
                             kGroundTruthMember}) {
    if (path == m) return true;
  }
  return (path.starts_with(kRgbDir) && path.size() > kRgbDir.size()) ||
         (path.starts_with(kDepthDir) && path.size() > kDepthDir.size());
}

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

// Shared by the CSV streams: splits rows, checks the header and column count,
// tracks time order, and batches records into the sink.
template <typename Record>
class CsvStream : public MemberHandler {
 public:
  CsvStream(std::string file,
            std::string_view header,
            const BundleReaderOptions& options,
            ValidationReport& report)
      : file_(std::move(file)),
        options_(options),
        report_(report),
        splitter_(options.limits.max_csv_line_bytes,
                  [this](int64_t line, const std::vector<std::string_view>& f) {
                    Row(line, f);
                  }) {
    size_t start = 0;
    while (start <= header.size()) {
      size_t comma = header.find(',', start);
      if (comma == std::string_view::npos) comma = header.size();
      columns_.emplace_back(header.substr(start, comma - start));
      start = comma + 1;
    }
  }

  void Feed(std::string_view chunk) override {
    if (sink_error_.ok() && !splitter_.Feed(chunk)) ReportSplitError();
  }

  Status Finish() override {
    if (!splitter_.Finish()) ReportSplitError();
    if (!saw_header_ && !split_failed_) {
      report_.AddError(file_, 0, "", "is empty: the header line is missing");
    }
    FinishRecords();
    if (sink_error_.ok()) Flush();
    return sink_error_;
  }

 protected:
  // Parses the fields of one data row (column count already checked) into
  // `out`, reporting problems; returns false when the row is bad.
  virtual bool Parse(int64_t line,
                     const std::vector<std::string_view>& f,
                     Record& out) = 0;
  virtual Status Deliver(std::span<const Record> batch) = 0;
  // Time of a parsed record, for ordering.
  virtual Time TimeOf(const Record& r) const = 0;
  // Whether two records may share a time stamp (wifi rows of one scan, several
  // sonars).
  virtual bool AllowEqualTimes() const { return false; }
  // Hook for streams that group rows (wifi) to hand over a pending record at
  // the end.
  virtual void FinishRecords() {}

  void Error(int64_t line,
             const std::string& field,
             const std::string& message) {
    report_.AddError(file_, line, field, message);
  }

  template <typename T>
  bool Field(int64_t line, size_t column, const StatusOr<T>& parsed, T& out) {
    if (!parsed.ok()) {
      Error(line, columns_[column], parsed.status().message());
      return false;
    }
    out = *parsed;
    return true;
  }

  bool TimeField(int64_t line, std::string_view text, Time& out) {
    int64_t ns = 0;
    if (!Field(line, 0, ParseInt64Field(text), ns)) return false;
    if (ns < 0) {
      Error(line, "t_ns", "negative time");
      return false;
    }
    out = Time::FromNs(ns);
    return true;
  }

  void Emit(Record r) {
    batch_.push_back(std::move(r));
    if (batch_.size() >= options_.batch_size) Flush();
  }

  void Flush() {
    if (batch_.empty() || !sink_error_.ok()) return;
    // A report with errors means the sink's work will be thrown away; stop
    // feeding it.
    if (report_.ok()) sink_error_ = Deliver(batch_);
    batch_.clear();
  }

  std::string file_;
  std::vector<std::string> columns_;
  const BundleReaderOptions& options_;
  ValidationReport& report_;

 public:
  int64_t rows() const { return rows_; }
  std::optional<Time> first_time() const { return first_time_; }
  std::optional<Time> last_time() const { return last_time_; }

 private:
  void ReportSplitError() {
    if (split_failed_) return;
    split_failed_ = true;
    report_.AddError(file_, splitter_.line() + 1, "", *splitter_.error());
  }

  void Row(int64_t line, const std::vector<std::string_view>& fields) {
    if (!saw_header_) {
      saw_header_ = true;
      bool same = fields.size() == columns_.size();
      for (size_t i = 0; same && i < fields.size(); ++i)
        same = fields[i] == columns_[i];
      if (!same) {
        std::string got;
        for (size_t i = 0; i < fields.size(); ++i)
          got += (i ? "," : "") + std::string(fields[i]);
        std::string want;
        for (size_t i = 0; i < columns_.size(); ++i)
          want += (i ? "," : "") + columns_[i];
        Error(line, "", "header is '" + got + "', expected '" + want + "'");
        header_bad_ = true;
      }
      return;
    }
    if (header_bad_) return;
    if (fields.size() != columns_.size()) {
      Error(line,
            "",
            "has " + std::to_string(fields.size()) + " columns, expected " +
                std::to_string(columns_.size()));
      return;
    }
    Record r{};
    if (!Parse(line, fields, r)) return;
    const Time t = TimeOf(r);
    if (last_time_ &&
        (t < *last_time_ || (t == *last_time_ && !AllowEqualTimes()))) {
      Error(line,
            "t_ns",
            "time " + std::to_string(t.ns()) +
                " is not after the previous row's " +
                std::to_string(last_time_->ns()));
      return;
    }
    if (!first_time_) first_time_ = t;
    last_time_ = t;
    ++rows_;
    Accept(line, std::move(r));
  }

 protected:
  virtual void Accept(int64_t /*line*/, Record r) { Emit(std::move(r)); }

 private:
  CsvSplitter splitter_;
  bool saw_header_ = false;
  bool header_bad_ = false;
  bool split_failed_ = false;
  int64_t rows_ = 0;
  std::optional<Time> first_time_, last_time_;
  std::vector<Record> batch_;
  Status sink_error_;
};

class OdometryStream : public CsvStream<OdometrySample> {
 public:
  OdometryStream(const BundleReaderOptions& o,
                 ValidationReport& r,
                 BundleSink& sink)
      : CsvStream(std::string(kOdometryMember), kOdometryHeader, o, r),
        sink_(sink) {}
  double first_distance_m = 0, last_distance_m = 0;

 protected:
  bool Parse(int64_t line,
             const std::vector<std::string_view>& f,
             OdometrySample& s) override {
    bool ok = TimeField(line, f[0], s.t);
    ok = Field(line, 1, ParseDoubleField(f[1]), s.distance_m) && ok;
    if (!ok) return false;
    if (s.distance_m < 0) {
      Error(line, "distance_m", "negative cumulative distance");
      return false;
    }
    if (have_ && s.distance_m < last_distance_m) {
      Error(line,
            "distance_m",
            "the cumulative encoder distance decreased from " +
                internal::FormatDouble(last_distance_m) + " to " +
                internal::FormatDouble(s.distance_m));
      return false;
    }
    if (!have_) first_distance_m = s.distance_m;
    have_ = true;
    last_distance_m = s.distance_m;
    return true;
  }
  Status Deliver(std::span<const OdometrySample> b) override {
    return sink_.OnOdometry(b);
  }
  Time TimeOf(const OdometrySample& s) const override { return s.t; }

 private:
  BundleSink& sink_;
  bool have_ = false;
};

class OdometryPoseStream : public CsvStream<OdometryPose> {
 public:
  OdometryPoseStream(const BundleReaderOptions& o,
                     ValidationReport& r,
                     BundleSink& sink)
      : CsvStream(std::string(kOdometryPoseMember), kOdometryPoseHeader, o, r),
        sink_(sink) {}
  double path_length_m = 0;

 protected:
  bool Parse(int64_t line,
             const std::vector<std::string_view>& f,
             OdometryPose& p) override {
    double x = 0, y = 0, th = 0;
    bool ok = TimeField(line, f[0], p.t);
    ok = Field(line, 1, ParseDoubleField(f[1]), x) && ok;
    ok = Field(line, 2, ParseDoubleField(f[2]), y) && ok;
    ok = Field(line, 3, ParseDoubleField(f[3]), th) && ok;
    if (!ok) return false;
    p.odom_T_base = Rigid2d(x, y, th);
    if (prev_)
      path_length_m +=
          (p.odom_T_base.translation() - prev_->translation()).norm();
    prev_ = p.odom_T_base;
    return true;
  }
  Status Deliver(std::span<const OdometryPose> b) override {
    return sink_.OnOdometryPoses(b);
  }
  Time TimeOf(const OdometryPose& p) const override { return p.t; }

 private:
  BundleSink& sink_;
  std::optional<Rigid2d> prev_;
};

class CommandsStream : public CsvStream<MotorCommand> {
 public:
  CommandsStream(const BundleReaderOptions& o,
                 ValidationReport& r,
                 BundleSink& sink)
      : CsvStream(std::string(kCommandsMember), kCommandsHeader, o, r),
        sink_(sink) {}

 protected:
  bool Parse(int64_t line,
             const std::vector<std::string_view>& f,
             MotorCommand& c) override {
    bool ok = TimeField(line, f[0], c.t);
    return Field(line, 1, ParseMotorCommand(f[1]), c.kind) && ok;
  }
  Status Deliver(std::span<const MotorCommand> b) override {
    return sink_.OnCommands(b);
  }
  Time TimeOf(const MotorCommand& c) const override { return c.t; }

 private:
  BundleSink& sink_;
};

class FramesStream : public CsvStream<RgbdFrameRef> {
 public:
  FramesStream(const BundleReaderOptions& o,
               ValidationReport& r,
               BundleSink& sink,
               const Manifest& manifest,
               std::set<std::string>& referenced)
      : CsvStream(std::string(kFramesMember), kFramesHeader, o, r),
        sink_(sink),
        manifest_(manifest),
        referenced_(referenced) {}

 protected:
  bool Parse(int64_t line,
             const std::vector<std::string_view>& f,
             RgbdFrameRef& fr) override {
    bool ok = TimeField(line, f[0], fr.t);
    ok = Ref(line, "rgb", f[1], kRgbDir) && ok;
    ok = Ref(line, "depth", f[2], kDepthDir) && ok;
    if (!ok) return false;
    fr.rgb_ref = std::string(f[1]);
    fr.depth_ref = std::string(f[2]);
    return true;
  }
  bool Ref(int64_t line,
           const char* field,
           std::string_view path,
           std::string_view dir) {
    if (!path.starts_with(dir)) {
      Error(line,
            field,
            "'" + std::string(path) + "' must be under " + std::string(dir));
      return false;
    }
    if (manifest_.FindFile(path) == nullptr) {
      Error(line,
            field,
            "'" + std::string(path) + "' is not a member of the bundle");
      return false;
    }
    referenced_.insert(std::string(path));
    return true;
  }
  Status Deliver(std::span<const RgbdFrameRef> b) override {
    const int64_t first = delivered_;
    delivered_ += static_cast<int64_t>(b.size());
    return sink_.OnFrames(first, b);
  }
  Time TimeOf(const RgbdFrameRef& f) const override { return f.t; }

 private:
  BundleSink& sink_;
  const Manifest& manifest_;
  std::set<std::string>& referenced_;
  int64_t delivered_ = 0;
};

// One row of wifi.csv: a reading with its scan's time. Consecutive rows with
// the same time form one scan.
struct WifiRow {
  Time t;
  WifiReading reading;
};

class WifiStream : public CsvStream<WifiRow> {
 public:
  WifiStream(const BundleReaderOptions& o,
             ValidationReport& r,
             BundleSink& sink)
      : CsvStream(std::string(kWifiMember), kWifiHeader, o, r), sink_(sink) {}
  int64_t scans = 0;
  std::unordered_set<uint64_t> bssids;

 protected:
  bool Parse(int64_t line,
             const std::vector<std::string_view>& f,
             WifiRow& row) override {
    bool ok = TimeField(line, f[0], row.t);
    ok = Field(line, 1, Bssid::Parse(f[1]), row.reading.bssid) && ok;
    // Stored and shown as text: an SSID that is not UTF-8 must be written
    // escaped by the recorder.
    if (IsValidUtf8(f[2])) {
      row.reading.ssid = std::string(f[2]);
    } else {
      Error(line, "ssid", "is not UTF-8: '" + std::string(f[2]) + "'");
      ok = false;
    }
    int64_t freq = 0;
    if (Field(line, 3, ParseInt64Field(f[3]), freq)) {
      // 0 means unknown; otherwise the 2.4, 5 and 6 GHz bands.
      if (freq != 0 && (freq < 2400 || freq > 7125)) {
        Error(line,
              "freq_mhz",
              std::to_string(freq) + " MHz is not a WiFi channel frequency");
        ok = false;
      }
      row.reading.freq_mhz = static_cast<int>(freq);
    } else {
      ok = false;
    }
    if (Field(line, 4, ParseDoubleField(f[4]), row.reading.rssi_dbm)) {
      if (row.reading.rssi_dbm < kMinRssiDbm ||
          row.reading.rssi_dbm > kMaxRssiDbm) {
        Error(line,
              "rssi_dbm",
              internal::FormatDouble(row.reading.rssi_dbm) +
                  " dBm is outside [-120, 0]");
        ok = false;
      }
    } else {
      ok = false;
    }
    if (!f[5].empty()) {
      double noise = 0;
      if (Field(line, 5, ParseDoubleField(f[5]), noise)) {
        if (noise < kMinNoiseDbm || noise > kMaxRssiDbm) {
          Error(line,
                "noise_dbm",
                internal::FormatDouble(noise) + " dBm is outside [-150, 0]");
          ok = false;
        }
        row.reading.noise_dbm = noise;
      } else {
        ok = false;
      }
    }
    return ok;
  }
  bool AllowEqualTimes() const override { return true; }
  Time TimeOf(const WifiRow& r) const override { return r.t; }

  void Accept(int64_t line, WifiRow row) override {
    if (pending_ && pending_->t != row.t) EmitPending();
    if (!pending_) pending_ = WifiScan{row.t, {}};
    for (const auto& r : pending_->readings) {
      if (r.bssid == row.reading.bssid) {
        Error(line,
              "bssid",
              row.reading.bssid.ToString() + " appears twice in one scan");
        return;
      }
    }
    bssids.insert(row.reading.bssid.bits());
    pending_->readings.push_back(std::move(row.reading));
  }
  void FinishRecords() override {
    if (pending_) EmitPending();
    FlushScans();
  }

 public:
  Status Finish() override {
    RFS_RETURN_IF_ERROR(CsvStream::Finish());
    return status_;
  }

 protected:
  Status Deliver(std::span<const WifiRow>) override { return Status::Ok(); }

 private:
  void EmitPending() {
    ++scans;
    scans_.push_back(std::move(*pending_));
    pending_.reset();
    if (scans_.size() >= options_.batch_size) FlushScans();
  }
  void FlushScans() {
    if (scans_.empty()) return;
    if (report_.ok() && status_.ok()) status_ = sink_.OnWifiScans(scans_);
    scans_.clear();
  }

  BundleSink& sink_;
  std::optional<WifiScan> pending_;
  std::vector<WifiScan> scans_;
  Status status_;
};

class SonarStream : public CsvStream<SonarReading> {
 public:
  SonarStream(const BundleReaderOptions& o,
              ValidationReport& r,
              BundleSink& sink)
      : CsvStream(std::string(kSonarMember), kSonarHeader, o, r), sink_(sink) {}

 protected:
  bool Parse(int64_t line,
             const std::vector<std::string_view>& f,
             SonarReading& s) override {
    bool ok = TimeField(line, f[0], s.t);
    int64_t sensor = 0;
    if (Field(line, 1, ParseInt64Field(f[1]), sensor) &&
        (sensor < 0 || sensor > 255)) {
      Error(line, "sensor", "sensor index must be within [0, 255]");
      ok = false;
    }
    s.sensor = static_cast<int>(sensor);
    if (Field(line, 2, ParseDoubleField(f[2]), s.range_m)) {
      if (s.range_m < 0 || s.range_m > kMaxRangeM) {
        Error(line, "range_m", "range must be within [0, 100] m");
        ok = false;
      }
    } else {
      ok = false;
    }
    return ok;
  }
  bool AllowEqualTimes() const override { return true; }
  Status Deliver(std::span<const SonarReading> b) override {
    return sink_.OnSonar(b);
  }
  Time TimeOf(const SonarReading& s) const override { return s.t; }

 private:
  BundleSink& sink_;
};

class WheelEncodersStream : public CsvStream<WheelEncoderSample> {
 public:
  WheelEncodersStream(const BundleReaderOptions& o,
                      ValidationReport& r,
                      BundleSink& sink)
      : CsvStream(
            std::string(kWheelEncodersMember), kWheelEncodersHeader, o, r),
        sink_(sink) {}

 protected:
  bool Parse(int64_t line,
             const std::vector<std::string_view>& f,
             WheelEncoderSample& w) override {
    bool ok = TimeField(line, f[0], w.t);
    ok = Field(line, 1, ParseInt64Field(f[1]), w.left_ticks) && ok;
    return Field(line, 2, ParseInt64Field(f[2]), w.right_ticks) && ok;
  }
  Status Deliver(std::span<const WheelEncoderSample> b) override {
    return sink_.OnWheelEncoders(b);
  }
  Time TimeOf(const WheelEncoderSample& w) const override { return w.t; }

 private:
  BundleSink& sink_;
};

class ScansStream : public CsvStream<Scan2d> {
 public:
  ScansStream(const BundleReaderOptions& o,
              ValidationReport& r,
              BundleSink& sink)
      : CsvStream(std::string(kScansMember), kScansHeader, o, r), sink_(sink) {}

 protected:
  bool Parse(int64_t line,
             const std::vector<std::string_view>& f,
             Scan2d& s) override {
    bool ok = TimeField(line, f[0], s.t);
    ok = Field(line, 1, ParseDoubleField(f[1]), s.angle_min_rad) && ok;
    ok = Field(line, 2, ParseDoubleField(f[2]), s.angle_increment_rad) && ok;
    ok = Field(line, 3, ParseDoubleField(f[3]), s.max_range_m) && ok;
    if (!ok) return false;
    if (std::abs(s.angle_min_rad) > 2 * std::numbers::pi) {
      Error(line, "angle_min_rad", "must be within [-2 pi, 2 pi]");
      return false;
    }
    if (!(s.angle_increment_rad > 0) ||
        s.angle_increment_rad > kMaxAngleIncrementRad) {
      Error(line, "angle_increment_rad", "must be within (0, 0.5] rad");
      return false;
    }
    if (!(s.max_range_m > 0) || s.max_range_m > kMaxRangeM) {
      Error(line, "max_range_m", "must be within (0, 100] m");
      return false;
    }
    std::string_view rest = f[4];
    while (!rest.empty()) {
      const size_t sp = rest.find(' ');
      const std::string_view tok = rest.substr(0, sp);
      auto v = ParseDoubleField(tok);
      if (!v.ok()) {
        Error(line,
              "ranges_m",
              "beam " + std::to_string(s.ranges_m.size()) + ": " +
                  v.status().message());
        return false;
      }
      if (*v < 0 || *v > kMaxRangeM) {
        Error(line,
              "ranges_m",
              "beam " + std::to_string(s.ranges_m.size()) +
                  " range outside [0, 100] m");
        return false;
      }
      s.ranges_m.push_back(static_cast<float>(*v));
      if (s.ranges_m.size() > static_cast<size_t>(kMaxScanBeams)) {
        Error(line,
              "ranges_m",
              "more than " + std::to_string(kMaxScanBeams) + " beams");
        return false;
      }
      if (sp == std::string_view::npos) break;
      rest.remove_prefix(sp + 1);
    }
    if (s.ranges_m.empty()) {
      Error(line, "ranges_m", "a scan needs at least one beam");
      return false;
    }
    if (std::abs(s.angle_min_rad +
                 s.angle_increment_rad * (s.ranges_m.size() - 1)) >
        2 * std::numbers::pi) {
      Error(line, "ranges_m", "the beams span more than [-2 pi, 2 pi]");
      return false;
    }
    return true;
  }
  Status Deliver(std::span<const Scan2d> b) override {
    return sink_.OnScans(b);
  }
  Time TimeOf(const Scan2d& s) const override { return s.t; }

 private:
  BundleSink& sink_;
};

class GroundTruthStream : public CsvStream<GroundTruthPose> {
 public:
  GroundTruthStream(const BundleReaderOptions& o,
                    ValidationReport& r,
                    BundleSink& sink)
      : CsvStream(std::string(kGroundTruthMember), kGroundTruthHeader, o, r),
        sink_(sink) {}

 protected:
  bool Parse(int64_t line,
             const std::vector<std::string_view>& f,
             GroundTruthPose& p) override {
    double v[7] = {0, 0, 0, 0, 0, 0, 1};
    bool ok = TimeField(line, f[0], p.t);
    for (size_t i = 0; i < 7; ++i)
      ok = Field(line, i + 1, ParseDoubleField(f[i + 1]), v[i]) && ok;
    if (!ok) return false;
    const double norm =
        std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
    if (std::abs(norm - 1) > 1e-3) {
      Error(line,
            "qw",
            "the quaternion's norm is " + internal::FormatDouble(norm) +
                ", not 1");
      return false;
    }
    p.reference_T_body = Rigid3d(Eigen::Vector3d(v[0], v[1], v[2]),
                                 Eigen::Quaterniond(v[6], v[3], v[4], v[5]));
    return true;
  }
  Status Deliver(std::span<const GroundTruthPose> b) override {
    return sink_.OnGroundTruth(b);
  }
  Time TimeOf(const GroundTruthPose& p) const override { return p.t; }

 private:
  BundleSink& sink_;
};

// landmarks.json: bounded in size, parsed whole.
class LandmarksMember : public MemberHandler {
 public:
  LandmarksMember(const BundleReaderOptions& o,
                  ValidationReport& r,
                  BundleSink& sink)
      : options_(o), report_(r), sink_(sink) {}
  int64_t count = 0;

  void Feed(std::string_view chunk) override { text_.append(chunk); }
  Status Finish() override {
    const std::string file(kLandmarksMember);
    if (JsonNestingDepth(text_, kMaxJsonDepth) > kMaxJsonDepth) {
      report_.AddError(file,
                       0,
                       "",
                       "nests arrays and objects deeper than " +
                           std::to_string(kMaxJsonDepth) + " levels");
      return Status::Ok();
    }
    auto j = nlohmann::json::parse(text_, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("landmarks") ||
        !j["landmarks"].is_array()) {
      report_.AddError(file,
                       0,
                       "landmarks",
                       "must be a JSON object with a 'landmarks' array");
      return Status::Ok();
    }
    for (const auto& [key, value] : j.items()) {
      if (key != "landmarks") report_.AddError(file, 0, key, "unknown key");
    }
    std::vector<LandmarkEntry> entries;
    std::set<int> ids;
    const auto& list = j["landmarks"];
    for (size_t i = 0; i < list.size(); ++i) {
      const std::string field = "landmarks[" + std::to_string(i) + "]";
      const auto& e = list[i];
      if (!e.is_object() || !e.contains("text") || !e["text"].is_string()) {
        report_.AddError(
            file, 0, field, "must be an object with a 'text' string");
        continue;
      }
      LandmarkEntry entry;
      entry.text = e["text"].get<std::string>();
      for (const auto& [key, value] : e.items()) {
        if (key != "text" && key != "size_m")
          report_.AddError(file, 0, field + "." + key, "unknown key");
      }
      if (e.contains("size_m")) {
        if (!e["size_m"].is_number() || !(e["size_m"].get<double>() > 0) ||
            e["size_m"].get<double>() > 5) {
          report_.AddError(
              file, 0, field + ".size_m", "must be a size in (0, 5] m");
          continue;
        }
        entry.size_m = e["size_m"].get<double>();
      }
      auto parsed = ParseQrLandmark(entry.text);
      if (!parsed.ok()) {
        report_.AddError(
            file,
            0,
            field + ".text",
            parsed.status().message() + " (" + parsed.status().context() + ")");
        continue;
      }
      if (!ids.insert(parsed->id.value()).second) {
        report_.AddError(file,
                         0,
                         field + ".text",
                         "landmark id " + std::to_string(parsed->id.value()) +
                             " appears twice");
        continue;
      }
      entries.push_back(std::move(entry));
    }
    count = static_cast<int64_t>(entries.size());
    if (!report_.ok()) return Status::Ok();
    return sink_.OnLandmarks(entries);
  }

 private:
  const BundleReaderOptions& options_;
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
         BundleSink& sink,
         ValidationReport& report)
      : options_(options), sink_(sink), report_(report) {}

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

  std::unique_ptr<MemberHandler> MakeHandler(const std::string& name) {
    if (name == kOdometryMember)
      return Keep(odometry_ = new OdometryStream(options_, report_, sink_));
    if (name == kOdometryPoseMember)
      return Keep(poses_ = new OdometryPoseStream(options_, report_, sink_));
    if (name == kCommandsMember)
      return Keep(commands_ = new CommandsStream(options_, report_, sink_));
    if (name == kFramesMember)
      return Keep(frames_ = new FramesStream(
                      options_, report_, sink_, manifest_, referenced_));
    if (name == kWifiMember)
      return Keep(wifi_ = new WifiStream(options_, report_, sink_));
    if (name == kSonarMember)
      return Keep(sonar_ = new SonarStream(options_, report_, sink_));
    if (name == kWheelEncodersMember)
      return Keep(wheels_ = new WheelEncodersStream(options_, report_, sink_));
    if (name == kScansMember)
      return Keep(scans_ = new ScansStream(options_, report_, sink_));
    if (name == kGroundTruthMember)
      return Keep(groundtruth_ =
                      new GroundTruthStream(options_, report_, sink_));
    if (name == kLandmarksMember)
      return Keep(landmarks_ = new LandmarksMember(options_, report_, sink_));
    return std::make_unique<BlobMember>(name, NewSpoolFile(), sink_);
  }

  // Stream handlers outlive their member so their counts reach the stats; the
  // reader owns them.
  std::unique_ptr<MemberHandler> Keep(MemberHandler* h) {
    kept_.emplace_back(h);
    return std::unique_ptr<MemberHandler>(new Forward(h));
  }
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
    if (odometry_) {
      stats_.odometry_samples = odometry_->rows();
      stats_.distance_m =
          odometry_->last_distance_m - odometry_->first_distance_m;
      Span(odometry_->first_time(), odometry_->last_time());
    }
    if (poses_) {
      stats_.odometry_poses = poses_->rows();
      if (!odometry_) stats_.distance_m = poses_->path_length_m;
      Span(poses_->first_time(), poses_->last_time());
    }
    if (commands_) {
      stats_.commands = commands_->rows();
      Span(commands_->first_time(), commands_->last_time());
    }
    if (frames_) {
      stats_.frames = frames_->rows();
      Span(frames_->first_time(), frames_->last_time());
    }
    if (wifi_) {
      stats_.wifi_scans = wifi_->scans;
      stats_.wifi_readings = wifi_->rows();
      stats_.distinct_bssids = static_cast<int64_t>(wifi_->bssids.size());
      Span(wifi_->first_time(), wifi_->last_time());
    }
    if (sonar_) {
      stats_.sonar_readings = sonar_->rows();
      Span(sonar_->first_time(), sonar_->last_time());
    }
    if (wheels_) {
      stats_.wheel_encoder_samples = wheels_->rows();
      Span(wheels_->first_time(), wheels_->last_time());
    }
    if (scans_) {
      stats_.scans = scans_->rows();
      Span(scans_->first_time(), scans_->last_time());
    }
    if (groundtruth_) {
      stats_.groundtruth_poses = groundtruth_->rows();
      Span(groundtruth_->first_time(), groundtruth_->last_time());
    }
    if (landmarks_) stats_.landmarks = landmarks_->count;
  }

  const BundleReaderOptions& options_;
  BundleSink& sink_;
  ValidationReport& report_;
  BundleStats stats_;
  Manifest manifest_;
  std::set<std::string> seen_;
  std::set<std::string> referenced_;
  std::vector<std::unique_ptr<MemberHandler>> kept_;
  OdometryStream* odometry_ = nullptr;
  OdometryPoseStream* poses_ = nullptr;
  CommandsStream* commands_ = nullptr;
  FramesStream* frames_ = nullptr;
  WifiStream* wifi_ = nullptr;
  SonarStream* sonar_ = nullptr;
  WheelEncodersStream* wheels_ = nullptr;
  ScansStream* scans_ = nullptr;
  GroundTruthStream* groundtruth_ = nullptr;
  LandmarksMember* landmarks_ = nullptr;
  std::mt19937_64 rng_{std::random_device{}()};
  int64_t spool_count_ = 0;
};

}  // namespace

StatusOr<BundleStats> ReadBundle(const std::filesystem::path& bundle,
                                 const BundleReaderOptions& options,
                                 BundleSink& sink,
                                 ValidationReport& report) {
  Reader reader(options, sink, report);
  return reader.Run(bundle);
}

Status MemorySink::OnManifest(const Manifest& m) {
  manifest = m;
  return Status::Ok();
}
Status MemorySink::OnLandmarks(std::span<const LandmarkEntry> l) {
  landmarks.assign(l.begin(), l.end());
  return Status::Ok();
}
Status MemorySink::OnCommands(std::span<const MotorCommand> c) {
  commands.insert(commands.end(), c.begin(), c.end());
  return Status::Ok();
}
Status MemorySink::OnOdometry(std::span<const OdometrySample> s) {
  odometry.insert(odometry.end(), s.begin(), s.end());
  return Status::Ok();
}
Status MemorySink::OnOdometryPoses(std::span<const OdometryPose> p) {
  odometry_poses.insert(odometry_poses.end(), p.begin(), p.end());
  return Status::Ok();
}
Status MemorySink::OnFrames(int64_t first_index,
                            std::span<const RgbdFrameRef> f) {
  if (first_index != static_cast<int64_t>(frames.size()))
    return InternalError("frame batches out of order");
  frames.insert(frames.end(), f.begin(), f.end());
  return Status::Ok();
}
Status MemorySink::OnWifiScans(std::span<const WifiScan> s) {
  wifi_scans.insert(wifi_scans.end(), s.begin(), s.end());
  return Status::Ok();
}
Status MemorySink::OnSonar(std::span<const SonarReading> r) {
  sonar.insert(sonar.end(), r.begin(), r.end());
  return Status::Ok();
}
Status MemorySink::OnWheelEncoders(std::span<const WheelEncoderSample> w) {
  wheel_encoders.insert(wheel_encoders.end(), w.begin(), w.end());
  return Status::Ok();
}
Status MemorySink::OnScans(std::span<const Scan2d> s) {
  scans.insert(scans.end(), s.begin(), s.end());
  return Status::Ok();
}
Status MemorySink::OnGroundTruth(std::span<const GroundTruthPose> p) {
  groundtruth.insert(groundtruth.end(), p.begin(), p.end());
  return Status::Ok();
}
Status MemorySink::OnBlob(const std::string& member,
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
