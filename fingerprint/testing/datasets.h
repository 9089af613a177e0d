#ifndef RFS_FINGERPRINT_TESTING_DATASETS_H_
#define RFS_FINGERPRINT_TESTING_DATASETS_H_

#include <filesystem>
#include <string>
#include <vector>

#include "core/status.h"
#include "fingerprint/evaluation.h"
#include "fingerprint/map_builder.h"
#include "sim/radio.h"

namespace rfs::fingerprint::testing {

// One set of a fingerprint dataset as the fingerprint library takes it: its
// scans as reference scans (for maps) and its windows as labelled queries.
struct DatasetSetData {
  std::string name;
  std::vector<ReferenceScan> scans;
  std::vector<LabelledQuery> windows;
};

// Imports ../shared/data/wifi-uji-lib through ingest::ImportUjiLib into
// `work_dir` and reads the dataset directory back (the path the CLI takes).
// Only tests and benchmarks use this; the library never links ingest/.
StatusOr<std::vector<DatasetSetData>> LoadUjiLib(
    const std::filesystem::path& uji_dir,
    const std::filesystem::path& work_dir,
    std::string* import_summary = nullptr);

// Concatenates the scans of the sets whose names match `patterns`
// (comma-separated shell patterns, as `eval locate --train`).
std::vector<ReferenceScan> ScansOf(const std::vector<DatasetSetData>& sets,
                                   const std::string& patterns);
std::vector<LabelledQuery> WindowsOf(const std::vector<DatasetSetData>& sets,
                                     const std::string& patterns);

// The distinct places (building, floor, position) of `queries`: the
// reference points of EvaluationOptions.
std::vector<EvaluationOptions::ReferencePoint> ReferencePointsOf(
    const std::vector<LabelledQuery>& queries);

// `queries` as `phone` reads them (a phone model emulated on a real
// dataset's scans): each reading through its transfer, -60 + gain (rssi +
// 60) + offset rounded to whole dB, and dropped below its detection
// threshold; a scan it heard nothing in is not sent, nor a window of none.
std::vector<LabelledQuery> ThroughPhone(std::vector<LabelledQuery> queries,
                                        const sim::PhoneModel& phone);

// Windows along a walk (QueriesAlongTrajectory) cut to their first scan,
// each scan once: a window of 1 s at 1 Hz holds one or two, and the next
// window's first may be this one's second.
std::vector<LabelledQuery> OneScanEach(
    const std::vector<LabelledQuery>& windows);

// Every scan of `queries` as its own single-scan query (a phone that sends
// one scan).
std::vector<LabelledQuery> SingleScans(
    const std::vector<LabelledQuery>& queries);

}  // namespace rfs::fingerprint::testing

#endif  // RFS_FINGERPRINT_TESTING_DATASETS_H_
