#ifndef RFS_STORAGE_OBJECT_GC_H_
#define RFS_STORAGE_OBJECT_GC_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/status.h"
#include "core/time.h"
#include "storage/database.h"
#include "storage/frame_store.h"

namespace rfs::storage {

// Every object a row names (the frames' colour and depth images), once
// each, in name order: one statement, so one snapshot on both backends.
StatusOr<std::vector<std::string>> ReferencedObjects(Database& db);

struct ObjectGcOptions {
  // Unreferenced objects written (or put again) less than this long ago are
  // kept: an ingest writes its objects before it commits the rows that refer
  // to them, so the grace must exceed the longest ingest. Lowering it frees
  // space sooner; only a store nobody writes to may use 0.
  Duration grace = Duration::FromMilliseconds(int64_t{24} * 3600 * 1000);
  // Count what would go, delete nothing.
  bool dry_run = false;
  Time now;
};

struct ObjectGcReport {
  int64_t listed = 0;  // Objects in the store.
  uint64_t listed_bytes = 0;
  int64_t referenced = 0;  // Kept: a frame row names them.
  int64_t young = 0;       // Kept: unreferenced, but within the grace.
  int64_t removed = 0;     // Deleted (or, with dry_run, to be deleted).
  uint64_t removed_bytes = 0;
  int64_t stale_temporaries = 0;  // Files of crashed writers (file store).
};

// Deletes the objects of `objects` that no row of `db` refers to and that
// are older than the grace period. The references are read first, in one
// transaction, and the store listed after: an object an ingest commits
// meanwhile was put within the grace and is kept. `progress`, when given,
// is called with the objects listed so far every 1000 objects. Errors of the
// database and the store; a failed delete stops the collection (what was
// removed before it is in no row, so the store stays consistent).
StatusOr<ObjectGcReport> CollectObjectGarbage(
    Database& db,
    FrameStore& objects,
    const ObjectGcOptions& options,
    const std::function<void(int64_t listed)>& progress = {});

}  // namespace rfs::storage

#endif  // RFS_STORAGE_OBJECT_GC_H_
