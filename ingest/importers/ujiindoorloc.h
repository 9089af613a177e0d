#ifndef RFS_INGEST_IMPORTERS_UJIINDOORLOC_H_
#define RFS_INGEST_IMPORTERS_UJIINDOORLOC_H_

#include <filesystem>
#include <vector>

#include "core/status.h"
#include "ingest/importers/fingerprint_dataset.h"

namespace rfs::ingest {

struct UjiIndoorLocImportOptions {
  // 0: every row is its own window (a single-scan query, as the dataset's
  // validation rows are meant). Positive: consecutive rows at the same
  // position, floor, building, user and phone whose times are at most this
  // apart form one window.
  double window_gap_s = 0;

  Status Validate() const;
};

// Imports UJIIndoorLoc (Torres-Sospedra et al., IPIN 2014; UCI ML
// repository) CSV files, the trainingData.csv / validationData.csv layout: a
// header "WAP001,...,WAPnnn,LONGITUDE,LATITUDE,FLOOR,BUILDINGID,SPACEID,
// RELATIVEPOSITION,USERID,PHONEID,TIMESTAMP", one scan per row, RSS 100 =
// not detected. Each file (or a folder's trainingData.csv and
// validationData.csv) becomes one set: trainingData -> "trn", validationData
// -> "tst", any other file its name. x/y are LONGITUDE/LATITUDE (metres, as
// the dataset gives them), floor FLOOR and building BUILDINGID; AP column j
// becomes SyntheticBssid(j); TIMESTAMP is Unix seconds. Errors: NotFound for
// a missing file; InvalidArgument with "file:line: field" for a header
// without the layout, a row with the wrong column count, an RSS that is not
// 100 or within [-150, 0], or a bad number; IoError for a failed write.
StatusOr<FingerprintImportSummary> ImportUjiIndoorLoc(
    const std::vector<std::filesystem::path>& inputs,
    const std::filesystem::path& out_dir,
    const UjiIndoorLocImportOptions& options = {});

}  // namespace rfs::ingest

#endif  // RFS_INGEST_IMPORTERS_UJIINDOORLOC_H_
