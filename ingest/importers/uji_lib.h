#ifndef RFS_INGEST_IMPORTERS_UJI_LIB_H_
#define RFS_INGEST_IMPORTERS_UJI_LIB_H_

#include <filesystem>
#include <string>
#include <vector>

#include "core/status.h"
#include "ingest/importers/fingerprint_dataset.h"

namespace rfs::ingest {

struct UjiLibImportOptions {
  // Month folders to import ("01", "25"); empty imports every db/MM folder.
  std::vector<std::string> months;
  // The floors that exist. Empty infers them: with at least 3 sets, a floor
  // recorded by only one set is taken not to exist (trn14's floor 0 in month
  // 01). Blocks on a floor that does not exist are reported, and corrected or
  // dropped (below), never kept as they are.
  std::vector<int> floors;
  // A block on a floor that does not exist takes the position (x, y, floor)
  // that every other set of its month records for the same point id; when
  // they disagree (or there are none) the block is dropped. Off: always
  // dropped. Either way the summary lists it.
  bool correct_bad_floors = true;
  // Consecutive scans at one position belong to one window (a visit) unless
  // their point ids differ or they are more than this apart. In month 01 the
  // scans of a visit are 0-8.1 s apart (3.5 s typically), and the two visits
  // of a route's turnaround point follow each other 8.2-13 s apart: time
  // alone cannot tell them apart, the id change does.
  double window_gap_s = 10.0;
  // The dataset's times are local clock readings without a zone; they are
  // converted with this offset east of UTC (0 keeps the reading as UTC).
  int utc_offset_minutes = 0;

  Status Validate() const;
};

// Imports the UJI long-term WiFi fingerprinting dataset (Mendoza-Silva et al.,
// Data 2018; Zenodo 10.5281/zenodo.1066041) from its folder layout
// `DIR/db/MM/{trn,tst}NN{rss,crd,tms,ids}.csv[.gz]` (DIR may also be the db
// folder or one month folder) into a fingerprint dataset directory at
// `out_dir` (WriteFingerprintDataset):
//  - one set per file group, named "trnNN-mMM" / "tstNN-mMM";
//  - RSS value 100 means "not detected" and becomes no reading; AP column j
//    becomes SyntheticBssid(j) (the column space is the same in every file);
//  - windows are runs of consecutive rows at the same coordinates and floor
//    (the dataset's visits: 6 scans about 3.5 s apart), split where the
//    point id changes or at gaps over window_gap_s. Positions come from the
//    coordinates, never the point ids (trn13's ids 90-96 are permuted);
//  - floors that do not exist are reported and corrected or dropped
//    (options).
// Errors: NotFound for a missing folder or file of a set; InvalidArgument
// with "file:line: field" for a row with the wrong column count, a value that
// is not an integer RSS (100 or within [-150, 0]), a bad coordinate, time or
// id, or files of one set with different row counts; IoError for a failed
// write. Nothing is written on error.
StatusOr<FingerprintImportSummary> ImportUjiLib(
    const std::filesystem::path& dir,
    const std::filesystem::path& out_dir,
    const UjiLibImportOptions& options = {});

// Parses a UJI time stamp "yyyymmddHHMMSSmmm" (local clock reading) minus
// `utc_offset_minutes`. InvalidArgument for anything else.
StatusOr<Time> ParseUjiTimestamp(std::string_view text,
                                 int utc_offset_minutes = 0);

}  // namespace rfs::ingest

#endif  // RFS_INGEST_IMPORTERS_UJI_LIB_H_
