#include "ingest/importers/ujiindoorloc.h"

#include <charconv>
#include <cmath>
#include <optional>
#include <set>
#include <string>

#include "ingest/importers/internal/fields.h"
#include "ingest/importers/internal/line_reader.h"

namespace rfs::ingest {
namespace {

namespace fs = std::filesystem;
using internal::FieldError;
using internal::LineReader;
using internal::TextPlace;

constexpr int kNotDetected = 100;
// The columns after the WAPs, in this order.
constexpr const char* kTrailing[] = {"LONGITUDE",
                                     "LATITUDE",
                                     "FLOOR",
                                     "BUILDINGID",
                                     "SPACEID",
                                     "RELATIVEPOSITION",
                                     "USERID",
                                     "PHONEID",
                                     "TIMESTAMP"};
constexpr size_t kTrailingCount = sizeof(kTrailing) / sizeof(kTrailing[0]);

std::string_view Unquote(std::string_view f) {
  if (f.size() >= 2 && f.front() == '"' && f.back() == '"')
    return f.substr(1, f.size() - 2);
  return f;
}

std::string SetName(const fs::path& file) {
  std::string stem = file.filename().string();
  if (stem.ends_with(".gz")) stem.resize(stem.size() - 3);
  if (const size_t dot = stem.rfind('.'); dot != std::string::npos && dot > 0)
    stem.resize(dot);
  if (stem == "trainingData") return "trn";
  if (stem == "validationData") return "tst";
  return internal::ToSafeName(std::move(stem), "set");
}

struct RowKey {
  double x = 0, y = 0;
  int floor = 0, building = 0;
  int64_t user = 0, phone = 0;
  bool operator==(const RowKey&) const = default;
};

StatusOr<DatasetSet> ReadCsv(const fs::path& path,
                             const UjiIndoorLocImportOptions& options,
                             FingerprintImportSummary& summary) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    return NotFoundError("no such file", path.string());
  RFS_ASSIGN_OR_RETURN(auto reader, LineReader::Open(path));
  DatasetSet set;
  set.name = SetName(path);
  size_t waps = 0;
  bool header = true;
  std::optional<RowKey> last_key;
  std::optional<Time> last_t;
  int64_t window = -1;
  while (true) {
    RFS_ASSIGN_OR_RETURN(std::optional<std::string_view> line, reader->Next());
    if (!line) break;
    ++summary.lines_read;
    if (!line->empty() && line->back() == '\r') line->remove_suffix(1);
    if (line->empty()) continue;
    const TextPlace at{reader->name(), reader->line_number()};
    const auto f = internal::SplitCommas(*line);
    if (header) {
      header = false;
      while (waps < f.size() && Unquote(f[waps]).starts_with("WAP")) ++waps;
      bool ok = waps > 0 && f.size() == waps + kTrailingCount;
      for (size_t k = 0; ok && k < kTrailingCount; ++k)
        ok = Unquote(f[waps + k]) == kTrailing[k];
      if (!ok) {
        return internal::LineError(
            at,
            "header is not 'WAP001,...,WAPnnn,LONGITUDE,LATITUDE,FLOOR,"
            "BUILDINGID,SPACEID,RELATIVEPOSITION,USERID,PHONEID,TIMESTAMP'");
      }
      if (summary.access_points != 0 &&
          summary.access_points != static_cast<int64_t>(waps)) {
        return internal::LineError(at,
                                   "has " + std::to_string(waps) +
                                       " WAP columns, an earlier file " +
                                       std::to_string(summary.access_points));
      }
      summary.access_points = static_cast<int64_t>(waps);
      continue;
    }
    RFS_RETURN_IF_ERROR(internal::ExpectFieldCount(
        at, f.size(), waps + kTrailingCount, "WAP001..WAPnnn + 9 columns"));
    DatasetScan s;
    for (size_t j = 0; j < waps; ++j) {
      int v = 0;
      const std::string_view text = f[j];
      const auto [end, err] =
          std::from_chars(text.data(), text.data() + text.size(), v);
      if (err != std::errc() || end != text.data() + text.size() ||
          (v != kNotDetected && (v < -150 || v > 0))) {
        return FieldError(at,
                          "WAP" + std::to_string(j + 1),
                          "'" + std::string(text) +
                              "' is not an RSS within [-150, 0] dBm or 100 "
                              "(not detected)");
      }
      if (v == kNotDetected) continue;
      WifiReading r;
      r.bssid = SyntheticBssid(static_cast<int>(j));
      r.rssi_dbm = v;
      s.scan.readings.push_back(std::move(r));
    }
    RFS_ASSIGN_OR_RETURN(s.x_m,
                         internal::ParseDoubleAt(at, "LONGITUDE", f[waps]));
    RFS_ASSIGN_OR_RETURN(s.y_m,
                         internal::ParseDoubleAt(at, "LATITUDE", f[waps + 1]));
    auto small_int = [&](size_t k) -> StatusOr<int64_t> {
      RFS_ASSIGN_OR_RETURN(int64_t v,
                           internal::ParseIntAt(at, kTrailing[k], f[waps + k]));
      if (v < 0 || v > 1'000'000)
        return FieldError(at, kTrailing[k], "out of range");
      return v;
    };
    RFS_ASSIGN_OR_RETURN(int64_t floor, small_int(2));
    RFS_ASSIGN_OR_RETURN(int64_t building, small_int(3));
    RFS_ASSIGN_OR_RETURN(int64_t user, small_int(6));
    RFS_ASSIGN_OR_RETURN(int64_t phone, small_int(7));
    RFS_ASSIGN_OR_RETURN(int64_t seconds,
                         internal::ParseIntAt(at, "TIMESTAMP", f[waps + 8]));
    if (seconds < 0 || seconds > INT64_MAX / 1'000'000'000)
      return FieldError(at, "TIMESTAMP", "out of range");
    s.floor = static_cast<int>(floor);
    s.building = static_cast<int>(building);
    s.device = "phone" + std::to_string(phone);
    s.scan.t = Time::FromNs(seconds * 1'000'000'000);
    const RowKey key{s.x_m, s.y_m, s.floor, s.building, user, phone};
    const bool joins =
        options.window_gap_s > 0 && last_key && *last_key == key &&
        std::abs((s.scan.t - *last_t).seconds()) <= options.window_gap_s;
    if (!joins) ++window;
    s.window = window;
    last_key = key;
    last_t = s.scan.t;
    set.scans.push_back(std::move(s));
  }
  if (header) return InvalidArgumentError("empty file", path.string());
  if (set.scans.empty())
    return InvalidArgumentError("no scan rows", path.string());
  return set;
}

}  // namespace

Status UjiIndoorLocImportOptions::Validate() const {
  if (!(window_gap_s >= 0) || !std::isfinite(window_gap_s))
    return InvalidArgumentError("must be 0 or positive", "window_gap_s");
  return Status::Ok();
}

StatusOr<FingerprintImportSummary> ImportUjiIndoorLoc(
    const std::vector<fs::path>& inputs,
    const fs::path& out_dir,
    const UjiIndoorLocImportOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  if (inputs.empty())
    return InvalidArgumentError("no input file", "ujiindoorloc import");
  std::vector<fs::path> files;
  for (const fs::path& input : inputs) {
    std::error_code ec;
    if (fs::is_directory(input, ec)) {
      bool any = false;
      for (const char* name : {"trainingData.csv", "validationData.csv"}) {
        if (fs::is_regular_file(input / name, ec)) {
          files.push_back(input / name);
          any = true;
        }
      }
      if (!any) {
        return NotFoundError(
            "folder without trainingData.csv or validationData.csv",
            input.string());
      }
    } else {
      files.push_back(input);
    }
  }
  FingerprintImportSummary summary;
  summary.kind = "ujiindoorloc";
  summary.input =
      inputs.size() == 1 ? inputs.front() : inputs.front().parent_path();
  summary.output = out_dir;
  FingerprintDataset dataset;
  dataset.kind = "ujiindoorloc";
  std::set<std::string> names;
  for (const fs::path& file : files) {
    if (!dataset.source.empty()) dataset.source += " ";
    dataset.source += file.string();
    RFS_ASSIGN_OR_RETURN(DatasetSet set, ReadCsv(file, options, summary));
    if (!names.insert(set.name).second) {
      return InvalidArgumentError(
          "two inputs give the set name '" + set.name + "'", file.string());
    }
    dataset.sets.push_back(std::move(set));
  }
  summary.CountSets(dataset);
  RFS_RETURN_IF_ERROR(WriteFingerprintDataset(dataset, out_dir));
  return summary;
}

}  // namespace rfs::ingest
