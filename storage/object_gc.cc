#include "storage/object_gc.h"

#include <string>
#include <unordered_set>
#include <vector>

namespace rfs::storage {
StatusOr<std::vector<std::string>> ReferencedObjects(Database& db) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db.Prepare("SELECT rgb_sha256 FROM frames UNION "
                 "SELECT depth_sha256 FROM frames ORDER BY 1"));
  std::vector<std::string> names;
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool has_row, stmt.Step());
    if (!has_row) return names;
    names.emplace_back(stmt.ColumnText(0));
  }
}

StatusOr<ObjectGcReport> CollectObjectGarbage(
    Database& db,
    FrameStore& objects,
    const ObjectGcOptions& options,
    const std::function<void(int64_t listed)>& progress) {
  RFS_ASSIGN_OR_RETURN(const std::vector<std::string> names,
                       ReferencedObjects(db));
  const std::unordered_set<std::string> referenced(names.begin(), names.end());
  ObjectGcReport report;
  std::vector<StoredObject> garbage;
  const Time cutoff = options.now - options.grace;
  RFS_RETURN_IF_ERROR(objects.ForEachObject([&](const StoredObject& object) {
    ++report.listed;
    report.listed_bytes += object.size_bytes;
    if (progress && report.listed % 1000 == 0) progress(report.listed);
    if (referenced.contains(object.sha256)) {
      ++report.referenced;
    } else if (object.written > cutoff) {
      ++report.young;
    } else {
      garbage.push_back(object);
    }
    return Status::Ok();
  }));
  // Deleted after the listing: a store need not support deletes while it
  // lists (S3's continuation tokens do; a directory walk may not).
  for (const StoredObject& object : garbage) {
    if (!options.dry_run) {
      const Status removed = objects.Remove(object.sha256);
      // Another collector got there first.
      if (!removed.ok() && removed.code() != StatusCode::kNotFound)
        return removed;
    }
    ++report.removed;
    report.removed_bytes += object.size_bytes;
  }
  if (!options.dry_run) {
    RFS_ASSIGN_OR_RETURN(report.stale_temporaries,
                         objects.RemoveStaleTemporaries(options.grace));
  }
  return report;
}

}  // namespace rfs::storage
