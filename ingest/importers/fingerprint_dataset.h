#ifndef RFS_INGEST_IMPORTERS_FINGERPRINT_DATASET_H_
#define RFS_INGEST_IMPORTERS_FINGERPRINT_DATASET_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/records.h"
#include "core/status.h"
#include "core/time.h"
#include "ingest/importers/import_summary.h"

namespace rfs::ingest {

// A public WiFi fingerprinting dataset as rfsurvey keeps it: named sets of
// WiFi scans, each taken at a known position (a surveyed reference point),
// grouped into windows (the consecutive scans of one stay at one point, which
// a localisation query sends together). Which sets train a fingerprint map
// and which are queries is chosen at evaluation time (`rfsurvey eval locate
// --train 'trn*' --queries 'tst*'`). The format on disk (docs/importers.md,
// "Fingerprint datasets") is a directory:
//   dataset.csv         key,value: format, version, kind, source
//   sets.csv            set,scans,windows,points
//   <set>/scans.csv     scan,window,visit,t_ns,x_m,y_m,floor,building,device
//                       (version 1 had no device column; it is read too)
//   <set>/readings.csv  scan,bssid,rssi_dbm,noise_dbm (noise empty: unknown)
// Only ingest/ reads and writes it; the fingerprint library gets the typed
// scans from the caller.
inline constexpr std::string_view kFingerprintDatasetFormat =
    "rfsurvey-fingerprint-dataset";
inline constexpr int kFingerprintDatasetVersion = 2;

// One scan with the position it was taken at (the dataset's local frame,
// metres) and its floor and building numbers as the dataset writes them.
struct DatasetScan {
  WifiScan scan;  // Readings with BSSID and RSSI (and noise when known).
  // Index of the window (one stay at one point) within its set, from 0.
  int64_t window = 0;
  // How many earlier windows of the set were at the same position (and
  // floor, building): 0 for the first visit, 1 for the second... UJI's
  // route goes out and back, so its visits 0 and 1 face opposite ways.
  int visit = 0;
  double x_m = 0;
  double y_m = 0;
  int floor = 0;
  int building = 0;
  // The device that took it ("S3", "phone13"), [A-Za-z0-9._-]*; empty when
  // the dataset does not say.
  std::string device;
};

struct DatasetSet {
  std::string name;                // "trn01-m01", "tst", ...: [A-Za-z0-9._-]+.
  std::vector<DatasetScan> scans;  // In the order taken, windows contiguous.
};

struct FingerprintDataset {
  std::string kind;    // "uji-lib", "ujiindoorloc".
  std::string source;  // What it was imported from (a path, as given).
  std::vector<DatasetSet> sets;
};

// Writes `dataset` as a directory at `out_dir`. The directory is built next
// to it and renamed into place, so a failed write leaves nothing; an existing
// fingerprint dataset at `out_dir` is replaced, any other existing path is
// refused (AlreadyExists). InvalidArgument for an invalid set name, a
// duplicate set, a set without scans or a non-finite position; IoError when
// the file system refuses.
Status WriteFingerprintDataset(const FingerprintDataset& dataset,
                               const std::filesystem::path& out_dir);

// The names of the sets of a dataset directory (from sets.csv), in file
// order.
StatusOr<std::vector<std::string>> ListFingerprintDatasetSets(
    const std::filesystem::path& dir);

// Reads a dataset directory, only the sets `keep` accepts (all when empty).
// Every row is checked: column count, numbers, BSSIDs, RSSI within
// [-150, 0] dBm, scans referenced by readings exist; errors are
// InvalidArgument with "<set>/readings.csv:<line>: <field>", NotFound for a
// missing directory or file, and FailedPrecondition for another format or
// version.
StatusOr<FingerprintDataset> ReadFingerprintDataset(
    const std::filesystem::path& dir,
    const std::vector<std::string>& keep = {});

// Whether `name` matches one of the comma-separated shell patterns in
// `patterns` ('*', '?', '[...]', as fnmatch without flags): "trn0*,trn10*".
bool SetNameMatches(std::string_view patterns, std::string_view name);

// What a fingerprint import wrote and what it skipped or changed.
struct FingerprintImportSummary {
  std::string kind;
  std::filesystem::path input;
  std::filesystem::path output;
  int64_t lines_read = 0;
  int64_t access_points = 0;  // Columns of the input's AP space.
  struct Set {
    std::string name;
    int64_t scans = 0;
    int64_t windows = 0;
    int64_t points = 0;  // Distinct (x, y, floor, building).
  };
  std::vector<Set> sets;
  std::vector<ImportNote> skipped;
  std::vector<ImportNote> adjusted;

  void AddSkipped(std::string_view reason, std::string where);
  void AddAdjusted(std::string_view reason, std::string where);
  // Fills `sets` from a dataset about to be written.
  void CountSets(const FingerprintDataset& dataset);
  // One paragraph, as ImportSummary::ToString.
  std::string ToString() const;
};

// A synthetic BSSID for AP column `index` of a dataset that numbers its APs
// instead of naming them (UJI): the locally administered unicast address
// 02:00:00:00:hh:ll. Column 0 is 02:00:00:00:00:00.
Bssid SyntheticBssid(int index);

}  // namespace rfs::ingest

#endif  // RFS_INGEST_IMPORTERS_FINGERPRINT_DATASET_H_
