#include "ingest/importers/fingerprint_dataset.h"

#include <fnmatch.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <tuple>

#include "core/text.h"
#include "ingest/importers/internal/fields.h"
#include "ingest/importers/internal/line_reader.h"
#include "ingest/internal/csv.h"

namespace rfs::ingest {
namespace {

namespace fs = std::filesystem;
using internal::FieldError;
using internal::LineReader;
using internal::TextPlace;

// Version 2 added the device column (version 1's files are read too).
constexpr const char* kScansHeaderV1 =
    "scan,window,visit,t_ns,x_m,y_m,floor,building";
constexpr const char* kScansHeader =
    "scan,window,visit,t_ns,x_m,y_m,floor,building,device";
constexpr const char* kReadingsHeader = "scan,bssid,rssi_dbm,noise_dbm";
constexpr const char* kSetsHeader = "set,scans,windows,points";
constexpr double kMinRssiDbm = -150;

// A device name: letters, digits, '.', '_', '-' (or none).
bool ValidDeviceName(std::string_view d) {
  for (char c : d) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_' &&
        c != '-')
      return false;
  }
  return true;
}
constexpr double kMaxRssiDbm = 0;

Status ValidateSetName(std::string_view name) {
  if (name.empty() || name.size() > 64 || name == "." || name == "..")
    return InvalidArgumentError("must be 1-64 characters of [A-Za-z0-9._-]",
                                "set '" + std::string(name) + "'");
  for (char c : name) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') ||
                    (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-';
    if (!ok)
      return InvalidArgumentError("must be 1-64 characters of [A-Za-z0-9._-]",
                                  "set '" + std::string(name) + "'");
  }
  return Status::Ok();
}

int64_t CountPoints(const DatasetSet& set) {
  std::set<std::tuple<double, double, int, int>> points;
  for (const DatasetScan& s : set.scans)
    points.insert({s.x_m, s.y_m, s.floor, s.building});
  return static_cast<int64_t>(points.size());
}

int64_t CountWindows(const DatasetSet& set) {
  std::set<int64_t> windows;
  for (const DatasetScan& s : set.scans) windows.insert(s.window);
  return static_cast<int64_t>(windows.size());
}

// Buffered text output whose errors surface at Close().
class TextOut {
 public:
  explicit TextOut(const fs::path& path)
      : path_(path), out_(path, std::ios::binary | std::ios::trunc) {}
  void Line(std::string_view text) {
    out_.write(text.data(), static_cast<std::streamsize>(text.size()));
    out_.put('\n');
  }
  Status Close() {
    out_.close();
    if (!out_) return IoError("write failed", path_.string());
    return Status::Ok();
  }
  bool opened() const { return out_.is_open(); }

 private:
  fs::path path_;
  std::ofstream out_;
};

Status WriteSet(const DatasetSet& set, const fs::path& dir) {
  std::error_code ec;
  fs::create_directory(dir, ec);
  if (ec)
    return IoError("cannot create directory: " + ec.message(), dir.string());
  TextOut scans(dir / "scans.csv");
  TextOut readings(dir / "readings.csv");
  if (!scans.opened() || !readings.opened())
    return IoError("cannot open for writing", dir.string());
  scans.Line(kScansHeader);
  readings.Line(kReadingsHeader);
  for (size_t i = 0; i < set.scans.size(); ++i) {
    const DatasetScan& s = set.scans[i];
    if (!std::isfinite(s.x_m) || !std::isfinite(s.y_m)) {
      return InvalidArgumentError("position is not finite",
                                  set.name + ": scan " + std::to_string(i));
    }
    if (!ValidDeviceName(s.device)) {
      return InvalidArgumentError("device must be [A-Za-z0-9._-]*",
                                  set.name + ": scan " + std::to_string(i));
    }
    scans.Line(std::to_string(i) + "," + std::to_string(s.window) + "," +
               std::to_string(s.visit) + "," + std::to_string(s.scan.t.ns()) +
               "," + FormatDouble(s.x_m) + "," + FormatDouble(s.y_m) + "," +
               std::to_string(s.floor) + "," + std::to_string(s.building) +
               "," + s.device);
    for (const WifiReading& r : s.scan.readings) {
      if (!std::isfinite(r.rssi_dbm) || r.rssi_dbm < kMinRssiDbm ||
          r.rssi_dbm > kMaxRssiDbm) {
        return InvalidArgumentError(
            "RSSI must be within [-150, 0] dBm",
            set.name + ": scan " + std::to_string(i) + ": rssi_dbm");
      }
      std::string line = std::to_string(i) + "," + r.bssid.ToString() + "," +
                         FormatDouble(r.rssi_dbm) + ",";
      if (r.noise_dbm) line += FormatDouble(*r.noise_dbm);
      readings.Line(line);
    }
  }
  RFS_RETURN_IF_ERROR(scans.Close());
  return readings.Close();
}

// dataset.csv values are free text kept to one unquoted field.
std::string OneField(std::string text) {
  for (char& c : text) {
    if (c == ',' || c == '\n' || c == '\r' || c == '"') c = ' ';
  }
  return text;
}

bool IsDatasetDir(const fs::path& dir) {
  std::error_code ec;
  return fs::is_regular_file(dir / "dataset.csv", ec) &&
         fs::is_regular_file(dir / "sets.csv", ec);
}

// Reads a small CSV file with a header into rows of fields.
struct CsvRow {
  int64_t line = 0;
  std::vector<std::string_view> fields;
};

// Calls `row` for every data line of `path` after checking its header.
template <typename RowFn>
Status ForEachRow(const fs::path& path,
                  const std::string& name,
                  std::string_view header,
                  RowFn&& row) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    return NotFoundError("no such file", path.string());
  RFS_ASSIGN_OR_RETURN(auto reader, LineReader::Open(path));
  bool first = true;
  const size_t columns = internal::SplitCommas(header).size();
  while (true) {
    RFS_ASSIGN_OR_RETURN(std::optional<std::string_view> line, reader->Next());
    if (!line) break;
    const TextPlace at{name, reader->line_number()};
    if (first) {
      first = false;
      if (*line != header) {
        return internal::LineError(
            at, "header is not '" + std::string(header) + "'");
      }
      continue;
    }
    if (line->empty()) continue;
    const auto fields = internal::SplitCommas(*line);
    RFS_RETURN_IF_ERROR(
        internal::ExpectFieldCount(at, fields.size(), columns, header));
    RFS_RETURN_IF_ERROR(row(at, fields));
  }
  if (first) return InvalidArgumentError("empty file (no header)", name);
  return Status::Ok();
}

StatusOr<int> ParseSmallInt(const TextPlace& at,
                            std::string_view field,
                            std::string_view text) {
  RFS_ASSIGN_OR_RETURN(int64_t v, internal::ParseIntAt(at, field, text));
  if (v < -1'000'000 || v > 1'000'000)
    return FieldError(at, field, "out of range");
  return static_cast<int>(v);
}

StatusOr<DatasetSet> ReadSet(const fs::path& dir,
                             const std::string& name,
                             int version) {
  DatasetSet set;
  set.name = name;
  RFS_RETURN_IF_ERROR(ForEachRow(
      dir / name / "scans.csv",
      name + "/scans.csv",
      version == 1 ? kScansHeaderV1 : kScansHeader,
      [&](const TextPlace& at,
          const std::vector<std::string_view>& f) -> Status {
        RFS_ASSIGN_OR_RETURN(int64_t scan,
                             internal::ParseIntAt(at, "scan", f[0]));
        if (scan != static_cast<int64_t>(set.scans.size())) {
          return FieldError(at,
                            "scan",
                            "expected " + std::to_string(set.scans.size()) +
                                " (scans are numbered in order from 0)");
        }
        DatasetScan s;
        RFS_ASSIGN_OR_RETURN(s.window,
                             internal::ParseIntAt(at, "window", f[1]));
        if (s.window < 0) return FieldError(at, "window", "negative");
        RFS_ASSIGN_OR_RETURN(s.visit, ParseSmallInt(at, "visit", f[2]));
        if (s.visit < 0) return FieldError(at, "visit", "negative");
        RFS_ASSIGN_OR_RETURN(int64_t t_ns,
                             internal::ParseIntAt(at, "t_ns", f[3]));
        s.scan.t = Time::FromNs(t_ns);
        RFS_ASSIGN_OR_RETURN(s.x_m, internal::ParseDoubleAt(at, "x_m", f[4]));
        RFS_ASSIGN_OR_RETURN(s.y_m, internal::ParseDoubleAt(at, "y_m", f[5]));
        RFS_ASSIGN_OR_RETURN(s.floor, ParseSmallInt(at, "floor", f[6]));
        RFS_ASSIGN_OR_RETURN(s.building, ParseSmallInt(at, "building", f[7]));
        if (version > 1) {
          if (!ValidDeviceName(f[8]))
            return FieldError(at, "device", "must be [A-Za-z0-9._-]*");
          s.device = std::string(f[8]);
        }
        set.scans.push_back(std::move(s));
        return Status::Ok();
      }));
  RFS_RETURN_IF_ERROR(ForEachRow(
      dir / name / "readings.csv",
      name + "/readings.csv",
      kReadingsHeader,
      [&](const TextPlace& at,
          const std::vector<std::string_view>& f) -> Status {
        RFS_ASSIGN_OR_RETURN(int64_t scan,
                             internal::ParseIntAt(at, "scan", f[0]));
        if (scan < 0 || scan >= static_cast<int64_t>(set.scans.size())) {
          return FieldError(
              at,
              "scan",
              "no scan " + std::to_string(scan) + " in " + name + "/scans.csv");
        }
        WifiReading r;
        StatusOr<Bssid> bssid = Bssid::Parse(f[1]);
        if (!bssid.ok())
          return FieldError(at, "bssid", bssid.status().message());
        r.bssid = *bssid;
        RFS_ASSIGN_OR_RETURN(r.rssi_dbm,
                             internal::ParseDoubleAt(at, "rssi_dbm", f[2]));
        if (r.rssi_dbm < kMinRssiDbm || r.rssi_dbm > kMaxRssiDbm)
          return FieldError(at, "rssi_dbm", "must be within [-150, 0] dBm");
        if (!f[3].empty()) {
          RFS_ASSIGN_OR_RETURN(double noise,
                               internal::ParseDoubleAt(at, "noise_dbm", f[3]));
          r.noise_dbm = noise;
        }
        set.scans[static_cast<size_t>(scan)].scan.readings.push_back(
            std::move(r));
        return Status::Ok();
      }));
  return set;
}

}  // namespace

Bssid SyntheticBssid(int index) {
  return Bssid((uint64_t{0x02} << 40) | static_cast<uint64_t>(index & 0xffff));
}

bool SetNameMatches(std::string_view patterns, std::string_view name) {
  const std::string text(name);
  size_t start = 0;
  while (start <= patterns.size()) {
    size_t comma = patterns.find(',', start);
    if (comma == std::string_view::npos) comma = patterns.size();
    const std::string pattern(patterns.substr(start, comma - start));
    if (!pattern.empty() && fnmatch(pattern.c_str(), text.c_str(), 0) == 0)
      return true;
    start = comma + 1;
  }
  return false;
}

Status WriteFingerprintDataset(const FingerprintDataset& dataset,
                               const fs::path& out_dir) {
  std::set<std::string> names;
  for (const DatasetSet& set : dataset.sets) {
    RFS_RETURN_IF_ERROR(ValidateSetName(set.name));
    if (!names.insert(set.name).second)
      return InvalidArgumentError("duplicate set", set.name);
    if (set.scans.empty())
      return InvalidArgumentError("set without scans", set.name);
  }
  if (dataset.sets.empty())
    return InvalidArgumentError("a dataset needs at least one set",
                                out_dir.string());
  std::error_code ec;
  const bool exists = fs::exists(out_dir, ec);
  if (exists && !IsDatasetDir(out_dir)) {
    return AlreadyExistsError(
        "exists and is not a fingerprint dataset directory; not replaced",
        out_dir.string());
  }
  fs::path target = out_dir;
  if (target.filename().empty()) target = target.parent_path();
  const fs::path tmp =
      target.parent_path() /
      ("." + target.filename().string() + ".tmp-" + std::to_string(::getpid()));
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp, ec);
  if (ec)
    return IoError("cannot create directory: " + ec.message(), tmp.string());
  auto fail = [&](Status s) {
    std::error_code ignored;
    fs::remove_all(tmp, ignored);
    return s;
  };
  {
    TextOut meta(tmp / "dataset.csv");
    meta.Line("key,value");
    meta.Line("format," + std::string(kFingerprintDatasetFormat));
    meta.Line("version," + std::to_string(kFingerprintDatasetVersion));
    meta.Line("kind," + OneField(dataset.kind));
    meta.Line("source," + OneField(dataset.source));
    Status s = meta.Close();
    if (!s.ok()) return fail(s);
  }
  {
    TextOut sets(tmp / "sets.csv");
    sets.Line(kSetsHeader);
    for (const DatasetSet& set : dataset.sets) {
      sets.Line(set.name + "," + std::to_string(set.scans.size()) + "," +
                std::to_string(CountWindows(set)) + "," +
                std::to_string(CountPoints(set)));
    }
    Status s = sets.Close();
    if (!s.ok()) return fail(s);
  }
  for (const DatasetSet& set : dataset.sets) {
    Status s = WriteSet(set, tmp / set.name);
    if (!s.ok()) return fail(s);
  }
  if (exists) {
    fs::remove_all(target, ec);
    if (ec) {
      return fail(IoError("cannot replace: " + ec.message(), target.string()));
    }
  }
  fs::rename(tmp, target, ec);
  if (ec)
    return fail(
        IoError("cannot rename into place: " + ec.message(), target.string()));
  return Status::Ok();
}

StatusOr<std::vector<std::string>> ListFingerprintDatasetSets(
    const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    return NotFoundError("no such directory", dir.string());
  std::map<std::string, std::string> meta;
  RFS_RETURN_IF_ERROR(ForEachRow(
      dir / "dataset.csv",
      "dataset.csv",
      "key,value",
      [&](const TextPlace&, const std::vector<std::string_view>& f) -> Status {
        meta[std::string(f[0])] = std::string(f[1]);
        return Status::Ok();
      }));
  if (meta["format"] != kFingerprintDatasetFormat) {
    return FailedPreconditionError(
        "not a fingerprint dataset (format '" + meta["format"] + "')",
        (dir / "dataset.csv").string());
  }
  int version = 0;
  for (int v = 1; v <= kFingerprintDatasetVersion; ++v) {
    if (meta["version"] == std::to_string(v)) version = v;
  }
  if (version == 0) {
    return FailedPreconditionError(
        "unsupported version '" + meta["version"] +
            "' (this build reads 1 "
            "to " +
            std::to_string(kFingerprintDatasetVersion) + ")",
        (dir / "dataset.csv").string());
  }
  std::vector<std::string> names;
  RFS_RETURN_IF_ERROR(
      ForEachRow(dir / "sets.csv",
                 "sets.csv",
                 kSetsHeader,
                 [&](const TextPlace& at,
                     const std::vector<std::string_view>& f) -> Status {
                   Status s = ValidateSetName(f[0]);
                   if (!s.ok()) return FieldError(at, "set", s.message());
                   names.emplace_back(f[0]);
                   return Status::Ok();
                 }));
  return names;
}

StatusOr<FingerprintDataset> ReadFingerprintDataset(
    const fs::path& dir, const std::vector<std::string>& keep) {
  RFS_ASSIGN_OR_RETURN(std::vector<std::string> names,
                       ListFingerprintDatasetSets(dir));
  FingerprintDataset dataset;
  dataset.source = dir.string();
  int version = kFingerprintDatasetVersion;  // The listing checked it.
  RFS_RETURN_IF_ERROR(ForEachRow(
      dir / "dataset.csv",
      "dataset.csv",
      "key,value",
      [&](const TextPlace&, const std::vector<std::string_view>& f) -> Status {
        if (f[0] == "kind") dataset.kind = std::string(f[1]);
        if (f[0] == "version") version = f[1] == "1" ? 1 : 2;
        return Status::Ok();
      }));
  const std::set<std::string> wanted(keep.begin(), keep.end());
  for (const std::string& name : names) {
    if (!wanted.empty() && !wanted.contains(name)) continue;
    RFS_ASSIGN_OR_RETURN(DatasetSet set, ReadSet(dir, name, version));
    dataset.sets.push_back(std::move(set));
  }
  return dataset;
}

void FingerprintImportSummary::AddSkipped(std::string_view reason,
                                          std::string where) {
  AddImportNote(skipped, reason, std::move(where));
}

void FingerprintImportSummary::AddAdjusted(std::string_view reason,
                                           std::string where) {
  AddImportNote(adjusted, reason, std::move(where));
}

void FingerprintImportSummary::CountSets(const FingerprintDataset& dataset) {
  sets.clear();
  for (const DatasetSet& set : dataset.sets) {
    sets.push_back({set.name,
                    static_cast<int64_t>(set.scans.size()),
                    CountWindows(set),
                    CountPoints(set)});
  }
}

std::string FingerprintImportSummary::ToString() const {
  int64_t scans = 0, windows = 0;
  for (const Set& s : sets) {
    scans += s.scans;
    windows += s.windows;
  }
  std::string out = "Imported " + input.string() + " (" + kind + ") into " +
                    output.string() + ": " + std::to_string(sets.size()) +
                    " sets, " + std::to_string(scans) + " scans in " +
                    std::to_string(windows) + " windows, " +
                    std::to_string(access_points) + " access point columns, " +
                    "from " + std::to_string(lines_read) + " input lines.";
  if (!sets.empty()) {
    out += " Sets:";
    for (size_t i = 0; i < sets.size(); ++i) {
      const Set& s = sets[i];
      out += std::string(i == 0 ? " " : ", ") + s.name + " (" +
             std::to_string(s.scans) + " scans, " + std::to_string(s.windows) +
             " windows, " + std::to_string(s.points) + " points)";
    }
    out += ".";
  }
  out += DescribeSkippedAndAdjusted(skipped, adjusted);
  return out;
}

}  // namespace rfs::ingest
