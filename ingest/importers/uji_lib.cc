#include "ingest/importers/uji_lib.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <regex>
#include <set>
#include <tuple>

#include "ingest/importers/internal/fields.h"
#include "ingest/importers/internal/line_reader.h"

namespace rfs::ingest {
namespace {

namespace fs = std::filesystem;
using internal::FieldError;
using internal::LineReader;
using internal::TextPlace;

constexpr int kNotDetected = 100;

// One scan row as the four files of a set give it.
struct RawRow {
  std::vector<std::pair<int, int>> readings;  // (AP column, RSS dBm).
  double x_m = 0;
  double y_m = 0;
  int floor = 0;
  Time t;
  int64_t id = 0;
};

struct RawSet {
  std::string name;   // "trn14-m01".
  std::string month;  // "01".
  // The phone, by the dataset's Readme: a Samsung Galaxy A5 (2017) took
  // month 25's training set 2 and test sets 6-10, a Galaxy S3 the rest.
  std::string device;
  std::vector<RawRow> rows;
  int columns = 0;
};

// A run of consecutive rows at one position: one visit.
struct Block {
  size_t begin = 0;
  size_t end = 0;  // Exclusive.
};

int64_t DaysFromCivil(int64_t y, unsigned m, unsigned d) {
  // Howard Hinnant's days_from_civil.
  y -= m <= 2;
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const unsigned yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<int64_t>(doe) - 719468;
}

// The file of a set, plain or gzip.
std::optional<fs::path> SetFile(const fs::path& folder,
                                const std::string& stem,
                                const char* what) {
  std::error_code ec;
  for (const char* suffix : {".csv", ".csv.gz"}) {
    fs::path p = folder / (stem + what + suffix);
    if (fs::is_regular_file(p, ec)) return p;
  }
  return std::nullopt;
}

// Calls `row` for each non-empty line of a set file.
template <typename RowFn>
Status ForEachLine(const fs::path& path,
                   FingerprintImportSummary& summary,
                   RowFn&& row) {
  RFS_ASSIGN_OR_RETURN(auto reader, LineReader::Open(path));
  while (true) {
    RFS_ASSIGN_OR_RETURN(std::optional<std::string_view> line, reader->Next());
    if (!line) break;
    ++summary.lines_read;
    if (!line->empty() && line->back() == '\r') line->remove_suffix(1);
    if (line->empty()) continue;
    const TextPlace at{reader->name(), reader->line_number()};
    RFS_RETURN_IF_ERROR(row(at, *line));
  }
  return Status::Ok();
}

StatusOr<int> ParseRss(const TextPlace& at, int column, std::string_view text) {
  int v = 0;
  const auto [end, ec] =
      std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() ||
      (v != kNotDetected && (v < -150 || v > 0))) {
    return FieldError(at,
                      "ap_" + std::to_string(column),
                      "'" + std::string(text) +
                          "' is not an RSS in dBm within [-150, 0] or 100 "
                          "(not detected)");
  }
  return v;
}

StatusOr<RawSet> ReadSet(const fs::path& folder,
                         const std::string& stem,
                         const std::string& month,
                         const UjiLibImportOptions& options,
                         FingerprintImportSummary& summary) {
  RawSet set;
  set.month = month;
  set.name = stem + "-m" + month;
  const bool a5 =
      month == "25" && (stem == "trn02" || stem == "tst06" || stem == "tst07" ||
                        stem == "tst08" || stem == "tst09" || stem == "tst10");
  set.device = a5 ? "GalaxyA5" : "GalaxyS3";
  std::optional<fs::path> files[4];
  const char* kinds[4] = {"rss", "crd", "tms", "ids"};
  for (int i = 0; i < 4; ++i) {
    files[i] = SetFile(folder, stem, kinds[i]);
    if (!files[i]) {
      return NotFoundError(
          "missing file of set " + stem + " (" + stem + kinds[i] + ".csv[.gz])",
          folder.string());
    }
  }
  RFS_RETURN_IF_ERROR(ForEachLine(
      *files[0], summary, [&](const TextPlace& at, std::string_view line) {
        const auto f = internal::SplitCommas(line);
        if (set.columns == 0) set.columns = static_cast<int>(f.size());
        if (static_cast<int>(f.size()) != set.columns) {
          return internal::LineError(
              at,
              "has " + std::to_string(f.size()) + " RSS columns, expected " +
                  std::to_string(set.columns) + " as on its first line");
        }
        RawRow row;
        for (int j = 0; j < set.columns; ++j) {
          RFS_ASSIGN_OR_RETURN(int v, ParseRss(at, j, f[j]));
          if (v != kNotDetected) row.readings.push_back({j, v});
        }
        set.rows.push_back(std::move(row));
        return Status::Ok();
      }));
  size_t i = 0;
  auto count_check = [&](const fs::path& path) -> Status {
    if (i != set.rows.size()) {
      return InvalidArgumentError("has " + std::to_string(i) +
                                      " rows, the RSS file " +
                                      std::to_string(set.rows.size()),
                                  path.filename().string());
    }
    return Status::Ok();
  };
  auto too_many = [&](const TextPlace& at) {
    return internal::LineError(
        at, "more rows than the RSS file's " + std::to_string(set.rows.size()));
  };
  RFS_RETURN_IF_ERROR(ForEachLine(
      *files[1], summary, [&](const TextPlace& at, std::string_view line) {
        if (i >= set.rows.size()) return too_many(at);
        const auto f = internal::SplitCommas(line);
        RFS_RETURN_IF_ERROR(
            internal::ExpectFieldCount(at, f.size(), 3, "x,y,floor"));
        RawRow& row = set.rows[i++];
        RFS_ASSIGN_OR_RETURN(row.x_m, internal::ParseDoubleAt(at, "x", f[0]));
        RFS_ASSIGN_OR_RETURN(row.y_m, internal::ParseDoubleAt(at, "y", f[1]));
        RFS_ASSIGN_OR_RETURN(double floor,
                             internal::ParseDoubleAt(at, "floor", f[2]));
        if (floor != std::floor(floor) || std::abs(floor) > 1000)
          return FieldError(at, "floor", "not a floor number");
        row.floor = static_cast<int>(floor);
        return Status::Ok();
      }));
  RFS_RETURN_IF_ERROR(count_check(*files[1]));
  i = 0;
  RFS_RETURN_IF_ERROR(ForEachLine(
      *files[2], summary, [&](const TextPlace& at, std::string_view line) {
        if (i >= set.rows.size()) return too_many(at);
        StatusOr<Time> t = ParseUjiTimestamp(line, options.utc_offset_minutes);
        if (!t.ok()) return FieldError(at, "time", t.status().message());
        set.rows[i++].t = *t;
        return Status::Ok();
      }));
  RFS_RETURN_IF_ERROR(count_check(*files[2]));
  i = 0;
  RFS_RETURN_IF_ERROR(ForEachLine(
      *files[3], summary, [&](const TextPlace& at, std::string_view line) {
        if (i >= set.rows.size()) return too_many(at);
        RFS_ASSIGN_OR_RETURN(int64_t id, internal::ParseIntAt(at, "id", line));
        if (id < 0) return FieldError(at, "id", "negative");
        set.rows[i++].id = id;
        return Status::Ok();
      }));
  RFS_RETURN_IF_ERROR(count_check(*files[3]));
  if (set.rows.empty())
    return InvalidArgumentError("set without rows", files[0]->string());
  return set;
}

// The point number PPP of an id MMCCTPPPSS.
int64_t PointOf(int64_t id) { return (id / 100) % 1000; }

std::vector<Block> SplitBlocks(const RawSet& set, double gap_s) {
  std::vector<Block> blocks;
  for (size_t i = 0; i < set.rows.size(); ++i) {
    const RawRow& r = set.rows[i];
    bool same = false;
    if (i > 0) {
      const RawRow& p = set.rows[i - 1];
      // The point id only separates back-to-back visits of one place (the
      // turnaround of the route); it never joins scans.
      same = r.x_m == p.x_m && r.y_m == p.y_m && r.floor == p.floor &&
             PointOf(r.id) == PointOf(p.id) &&
             std::abs((r.t - p.t).seconds()) <= gap_s;
    }
    if (same) {
      blocks.back().end = i + 1;
    } else {
      blocks.push_back({i, i + 1});
    }
  }
  return blocks;
}

// The month folders to import, as (month, folder).
StatusOr<std::vector<std::pair<std::string, fs::path>>> MonthFolders(
    const fs::path& dir, const std::vector<std::string>& wanted) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    return NotFoundError("no such directory", dir.string());
  static const std::regex kMonth("[0-9][0-9]");
  static const std::regex kRss("(trn|tst)[0-9][0-9]rss\\.csv(\\.gz)?");
  fs::path db = dir;
  if (fs::is_directory(dir / "db", ec)) db = dir / "db";
  std::vector<std::pair<std::string, fs::path>> months;
  bool has_rss = false;
  for (const auto& entry : fs::directory_iterator(db, ec)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_directory() && std::regex_match(name, kMonth))
      months.push_back({name, entry.path()});
    if (entry.is_regular_file() && std::regex_match(name, kRss)) has_rss = true;
  }
  if (ec) return IoError("cannot list: " + ec.message(), db.string());
  if (months.empty() && has_rss) {
    // A month folder itself.
    fs::path p = db.lexically_normal();
    if (p.filename().empty()) p = p.parent_path();
    std::string name = p.filename().string();
    if (!std::regex_match(name, kMonth)) name = "00";
    months.push_back({name, db});
  }
  std::sort(months.begin(), months.end());
  if (!wanted.empty()) {
    std::vector<std::pair<std::string, fs::path>> kept;
    for (const std::string& m : wanted) {
      auto it = std::find_if(months.begin(), months.end(), [&](const auto& e) {
        return e.first == m;
      });
      if (it == months.end())
        return NotFoundError("no month folder " + m, db.string());
      kept.push_back(*it);
    }
    months = std::move(kept);
  }
  if (months.empty()) {
    return NotFoundError(
        "no UJI month folders (db/MM with trnNNrss.csv[.gz]) found",
        dir.string());
  }
  return months;
}

std::string Coordinates(double x, double y, int floor) {
  char text[96];
  std::snprintf(text, sizeof(text), "(%.3f, %.3f) floor %d", x, y, floor);
  return text;
}

// Every set of the month folders, all with the same AP columns.
StatusOr<std::vector<RawSet>> ReadSets(
    const std::vector<std::pair<std::string, fs::path>>& months,
    const UjiLibImportOptions& options,
    FingerprintImportSummary& summary) {
  static const std::regex kRss("(trn|tst)([0-9][0-9])rss\\.csv(\\.gz)?");
  std::vector<RawSet> sets;
  for (const auto& [month, folder] : months) {
    std::set<std::string> stems;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(folder, ec)) {
      std::smatch m;
      const std::string name = entry.path().filename().string();
      if (entry.is_regular_file() && std::regex_match(name, m, kRss))
        stems.insert(m[1].str() + m[2].str());
    }
    if (ec) return IoError("cannot list: " + ec.message(), folder.string());
    // Training sets first, then tests, each by number ("trn" < "tst").
    for (const std::string& stem : stems) {
      RFS_ASSIGN_OR_RETURN(RawSet set,
                           ReadSet(folder, stem, month, options, summary));
      if (!sets.empty() && set.columns != sets.front().columns) {
        return InvalidArgumentError("has " + std::to_string(set.columns) +
                                        " AP columns, " + sets.front().name +
                                        " has " +
                                        std::to_string(sets.front().columns),
                                    set.name);
      }
      sets.push_back(std::move(set));
    }
  }
  return sets;
}

// The floors that exist: the option's, or those that two sets or more
// record (any floor when there are fewer than three sets).
std::set<int> ExistingFloors(const std::vector<RawSet>& sets,
                             const UjiLibImportOptions& options) {
  std::set<int> floors(options.floors.begin(), options.floors.end());
  if (!floors.empty()) return floors;
  std::map<int, std::set<std::string>> sets_per_floor;
  for (const RawSet& s : sets) {
    for (const RawRow& r : s.rows) sets_per_floor[r.floor].insert(s.name);
  }
  for (const auto& [floor, names] : sets_per_floor) {
    if (sets.size() < 3 || names.size() >= 2) floors.insert(floor);
  }
  return floors;
}

using Position = std::tuple<double, double, int>;  // x_m, y_m, floor.

// Where a block's scans were taken: its own position, or, when that is on a
// floor that does not exist, the one position every other set of the month
// gives its point id (when options allow). nullopt drops the block.
std::optional<Position> PlaceBlock(const RawSet& set,
                                   const Block& b,
                                   const std::vector<RawSet>& sets,
                                   const std::set<int>& floors,
                                   const UjiLibImportOptions& options,
                                   FingerprintImportSummary& summary) {
  const RawRow& first = set.rows[b.begin];
  const double x = first.x_m, y = first.y_m;
  const int floor = first.floor;
  if (floors.contains(floor)) return Position{x, y, floor};
  const std::string where = set.name + " rows " + std::to_string(b.begin + 1) +
                            "-" + std::to_string(b.end);
  std::set<Position> elsewhere;
  const int64_t point = PointOf(first.id);
  bool one_point = true;
  for (size_t i = b.begin; i < b.end; ++i)
    one_point = one_point && PointOf(set.rows[i].id) == point;
  for (const RawSet& other : sets) {
    if (&other == &set || other.month != set.month) continue;
    for (const RawRow& r : other.rows) {
      if (PointOf(r.id) == point && floors.contains(r.floor))
        elsewhere.insert({r.x_m, r.y_m, r.floor});
    }
  }
  if (options.correct_bad_floors && one_point && elsewhere.size() == 1) {
    const auto& [cx, cy, cf] = *elsewhere.begin();
    summary.AddAdjusted(
        "scan blocks on a floor that does not exist, moved to the "
        "position every other set of the month records for their "
        "point id",
        where + ": " + Coordinates(x, y, floor) + " -> " +
            Coordinates(cx, cy, cf) + " (point id " + std::to_string(point) +
            ")");
    return *elsewhere.begin();
  }
  summary.AddSkipped(
      options.correct_bad_floors
          ? "scan blocks on a floor that does not exist, without one "
            "agreeing position for their point id in the other sets"
          : "scan blocks on a floor that does not exist",
      where + ": " + Coordinates(x, y, floor));
  return std::nullopt;
}

// A set's scans, one window per block; `sets` are all the sets, for
// PlaceBlock.
DatasetSet ConvertSet(const RawSet& set,
                      const std::vector<RawSet>& sets,
                      const std::set<int>& floors,
                      const UjiLibImportOptions& options,
                      FingerprintImportSummary& summary) {
  DatasetSet out;
  out.name = set.name;
  int64_t window = 0;
  std::map<Position, int> visits;
  for (const Block& b : SplitBlocks(set, options.window_gap_s)) {
    const std::optional<Position> position =
        PlaceBlock(set, b, sets, floors, options, summary);
    if (!position) continue;
    const auto& [x, y, floor] = *position;
    const int visit = visits[*position]++;
    for (size_t i = b.begin; i < b.end; ++i) {
      const RawRow& r = set.rows[i];
      DatasetScan s;
      s.scan.t = r.t;
      s.window = window;
      s.visit = visit;
      s.x_m = x;
      s.y_m = y;
      s.floor = floor;
      s.device = set.device;
      s.scan.readings.reserve(r.readings.size());
      for (const auto& [column, rss] : r.readings) {
        WifiReading reading;
        reading.bssid = SyntheticBssid(column);
        reading.rssi_dbm = rss;
        s.scan.readings.push_back(std::move(reading));
      }
      out.scans.push_back(std::move(s));
    }
    ++window;
  }
  return out;
}

}  // namespace

Status UjiLibImportOptions::Validate() const {
  if (!(window_gap_s > 0))
    return InvalidArgumentError("must be positive", "window_gap_s");
  if (utc_offset_minutes < -24 * 60 || utc_offset_minutes > 24 * 60)
    return InvalidArgumentError("must be within +-24 h", "utc_offset_minutes");
  static const std::regex kMonth("[0-9][0-9]");
  for (const std::string& m : months) {
    if (!std::regex_match(m, kMonth))
      return InvalidArgumentError("'" + m + "' is not two digits", "months");
  }
  return Status::Ok();
}

StatusOr<Time> ParseUjiTimestamp(std::string_view text,
                                 int utc_offset_minutes) {
  auto bad = [&] {
    return InvalidArgumentError("'" + std::string(text) +
                                "' is not a time yyyymmddHHMMSSmmm");
  };
  if (text.size() != 17) return bad();
  for (char c : text) {
    if (c < '0' || c > '9') return bad();
  }
  auto num = [&](size_t at, size_t n) {
    int64_t v = 0;
    for (size_t i = at; i < at + n; ++i) v = v * 10 + (text[i] - '0');
    return v;
  };
  const int64_t year = num(0, 4), month = num(4, 2), day = num(6, 2);
  const int64_t hour = num(8, 2), minute = num(10, 2), second = num(12, 2);
  const int64_t ms = num(14, 3);
  if (year < 1970 || month < 1 || month > 12 || day < 1 || day > 31 ||
      hour > 23 || minute > 59 || second > 60)
    return bad();
  const int64_t days = DaysFromCivil(
      year, static_cast<unsigned>(month), static_cast<unsigned>(day));
  const int64_t s = days * 86400 + hour * 3600 + minute * 60 + second -
                    int64_t{utc_offset_minutes} * 60;
  if (s < 0) return bad();
  return Time::FromNs(s * 1'000'000'000 + ms * 1'000'000);
}

StatusOr<FingerprintImportSummary> ImportUjiLib(
    const fs::path& dir,
    const fs::path& out_dir,
    const UjiLibImportOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  FingerprintImportSummary summary;
  summary.kind = "uji-lib";
  summary.input = dir;
  summary.output = out_dir;
  RFS_ASSIGN_OR_RETURN(auto months, MonthFolders(dir, options.months));
  RFS_ASSIGN_OR_RETURN(const std::vector<RawSet> sets,
                       ReadSets(months, options, summary));
  if (sets.empty()) return NotFoundError("no sets found", dir.string());
  summary.access_points = sets.front().columns;
  const std::set<int> floors = ExistingFloors(sets, options);

  FingerprintDataset dataset;
  dataset.kind = "uji-lib";
  dataset.source = dir.string();
  for (const RawSet& set : sets) {
    DatasetSet out = ConvertSet(set, sets, floors, options, summary);
    if (out.scans.empty()) {
      summary.AddSkipped("sets left without scans", set.name);
      continue;
    }
    dataset.sets.push_back(std::move(out));
  }
  summary.CountSets(dataset);
  RFS_RETURN_IF_ERROR(WriteFingerprintDataset(dataset, out_dir));
  return summary;
}

}  // namespace rfs::ingest
