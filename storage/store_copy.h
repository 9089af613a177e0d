#ifndef RFS_STORAGE_STORE_COPY_H_
#define RFS_STORAGE_STORE_COPY_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/status.h"
#include "storage/database.h"
#include "storage/frame_store.h"

namespace rfs::storage {

// Where a copy stands, for a progress bar: `done` of `total` in `phase`
// ("objects", "rows of TABLE", "verify objects", "verify rows of TABLE").
struct StoreCopyProgress {
  std::string phase;
  int64_t done = 0;
  int64_t total = 0;
};

struct StoreCopyOptions {
  // Rows per transaction in the target: an interrupted copy keeps whole
  // batches. Larger batches commit less often; smaller lose less work.
  int batch_rows = 2000;
  std::function<void(const StoreCopyProgress&)> progress;
};

struct TableCopyCount {
  std::string table;
  int64_t source_rows = 0;
  int64_t copied = 0;   // Inserted by this call.
  int64_t present = 0;  // Already in the target, equal to the source's.
};

struct StoreCopyReport {
  std::vector<TableCopyCount> tables;
  int64_t objects = 0;  // Referenced by the source's rows.
  int64_t objects_copied = 0;
  uint64_t bytes_copied = 0;
  int64_t objects_verified = 0;
};

// Copies every row of the SQLite database `from_db` and every object its
// frames refer to into `to_db` (either backend, migrated to the same schema
// version) and `to_objects`, keeping every key, then verifies the copy.
//
// Objects go first and rows after, parents before children, so the target
// never holds a row whose object or parent is missing, also when the copy
// is interrupted. A rerun resumes: an object the target has is not sent
// again, and a row whose key the target holds is compared instead of
// inserted. A row that differs is kAlreadyExists naming the table and key:
// the target holds other data under the same ids (nothing of that table is
// written). The verification counts every table's source rows in the target
// and reads every copied object back, checking its SHA-256 (kDataLoss
// naming the object when one does not match).
//
// The source must not change meanwhile (stop its server first).
StatusOr<StoreCopyReport> CopyStore(Database& from_db,
                                    FrameStore& from_objects,
                                    Database& to_db,
                                    FrameStore& to_objects,
                                    const StoreCopyOptions& options = {});

}  // namespace rfs::storage

#endif  // RFS_STORAGE_STORE_COPY_H_
