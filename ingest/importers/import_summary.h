#ifndef RFS_INGEST_IMPORTERS_IMPORT_SUMMARY_H_
#define RFS_INGEST_IMPORTERS_IMPORT_SUMMARY_H_

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/time.h"
#include "ingest/manifest.h"

namespace rfs::ingest {

// Input items that share one reason for being left out (or changed), with a
// few of their places so a user can look at them.
struct ImportNote {
  static constexpr size_t kMaxExamples = 5;

  std::string reason;  // "ODOM message: not used as odometry (see ...)".
  int64_t count = 0;
  std::vector<std::string> examples;  // Up to kMaxExamples: "rgb.txt:40".
};

// Counts one more item under `reason` in `notes` (a new note, in the order
// first seen, when no note has that reason yet) and keeps `where` as an
// example while the note has fewer than kMaxExamples.
void AddImportNote(std::vector<ImportNote>& notes,
                   std::string_view reason,
                   std::string where);

// The end of an importer's paragraph: " Nothing was skipped." or " Skipped N
// items: <notes>.", then " Adjusted N items: <notes>." when any were.
std::string DescribeSkippedAndAdjusted(const std::vector<ImportNote>& skipped,
                                       const std::vector<ImportNote>& adjusted);

// What an importer wrote into its bundle and what it did not. Every input
// line or file is either written, skipped with a reason, or refused with an
// error, so the counts here plus the notes account for the whole input.
struct ImportSummary {
  std::string kind;  // "tum", "7scenes", "carmen", "dpslam", "tinyslam".
  std::filesystem::path input;
  std::filesystem::path bundle;
  uint64_t bundle_bytes = 0;
  Manifest manifest;  // As written, with the file list.

  int64_t lines_read = 0;  // Text lines of the input logs and lists.
  int64_t frames = 0;
  int64_t scans = 0;
  int64_t odometry_poses = 0;
  int64_t wheel_encoder_samples = 0;
  int64_t groundtruth_poses = 0;
  std::optional<Time> first_time;  // Over every record written.
  std::optional<Time> last_time;

  // Items not written, grouped by reason in the order first seen.
  std::vector<ImportNote> skipped;
  // Items written with a change (a time moved, a sensor error code mapped to
  // "no return"), grouped the same way.
  std::vector<ImportNote> adjusted;

  void AddSkipped(std::string_view reason, std::string where);
  void AddAdjusted(std::string_view reason, std::string where);
  int64_t skipped_count() const;
  int64_t adjusted_count() const;
  // Extends [first_time, last_time] by t.
  void SawTime(Time t);

  // One paragraph for people: what was written where, then what was skipped
  // or changed and why.
  std::string ToString() const;
};

}  // namespace rfs::ingest

#endif  // RFS_INGEST_IMPORTERS_IMPORT_SUMMARY_H_
