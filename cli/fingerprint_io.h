#ifndef RFS_SERVER_CLI_FINGERPRINT_IO_H_
#define RFS_SERVER_CLI_FINGERPRINT_IO_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "core/status.h"
#include "fingerprint/evaluation.h"
#include "fingerprint/map_builder.h"

namespace rfs::cli {

// A fingerprint dataset directory (ingest/importers/fingerprint_dataset.h)
// split for `eval locate`: the scans of the training sets (one reference
// scan each) and the windows of the query sets (one labelled query each).
// Floors are building * 1000 + floor, so that UJIIndoorLoc's three
// buildings keep their floors apart.
struct LocateDataset {
  std::vector<std::string> train_sets;
  std::vector<std::string> query_sets;
  std::vector<fingerprint::ReferenceScan> reference;
  std::vector<fingerprint::LabelledQuery> queries;
  // Every distinct position of the dataset (for the exact-point rate).
  std::vector<fingerprint::EvaluationOptions::ReferencePoint> points;
};

struct LocateDatasetOptions {
  std::string train_patterns;  // "trn*", "trn0*,trn10*".
  std::string query_patterns;
  // One site per point instead of one per point and visit.
  bool pool_visits = false;
  // Each scan of a query window as its own query.
  bool single_scans = false;
};

// NotFound for a missing directory; InvalidArgument when a pattern matches
// no set (naming the pattern and the sets there are); the reader's errors.
StatusOr<LocateDataset> LoadLocateDataset(const std::filesystem::path& dir,
                                          const LocateDatasetOptions& options);

// A CDF plot of localisation errors, one curve per method, as PNG bytes.
// InvalidArgument without curves.
StatusOr<std::vector<uint8_t>> PlotErrorCdfPng(
    const std::vector<std::pair<std::string, std::vector<double>>>& curves,
    const std::string& title);

}  // namespace rfs::cli

#endif  // RFS_SERVER_CLI_FINGERPRINT_IO_H_
