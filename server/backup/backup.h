#ifndef RFS_SERVER_BACKUP_BACKUP_H_
#define RFS_SERVER_BACKUP_BACKUP_H_

#include <cstdint>
#include <filesystem>
#include <string>

#include "core/status.h"

namespace rfs::server::backup {

// A backup of an embedded data directory (SQLite + the file frame store) is
// one tar file:
//   backup.json                  what it holds (format, rfsurvey version,
//                                schema version, counts and bytes)
//   rfsurvey.db                  the database, copied with SQLite's online
//                                backup API: one consistent snapshot
//   frames/ab/cd/<sha256>        every frame-store object the snapshot
//                                refers to
//   spool/uploads/<id>.part      the bytes of uploads the snapshot has in
//                                progress (or complete and not ingested yet)
// Frame objects are written before the commit that refers to them and never
// rewritten, so the snapshot's objects are all there when it is taken and
// unchanged after: the backup is consistent while ingests, jobs and uploads
// go on. Tile caches and the ingest's spool of images are not backed up
// (they are rebuilt or discarded).
inline constexpr int kBackupFormatVersion = 1;

struct BackupSummary {
  int schema_version = 0;
  uint64_t database_bytes = 0;
  int64_t frames = 0;
  uint64_t frame_bytes = 0;
  int64_t uploads = 0;
  // Uploads of the snapshot whose bytes went away before they were copied
  // (their ingest finished meanwhile); after a restore they must be sent
  // again.
  int64_t uploads_missing = 0;
};

// Backs the data directory at `data_dir` up into the tar file `output`
// (written under a temporary name beside it, synced, then renamed), while a
// server may be running on it. Every frame object is checked against its
// SHA-256 as it is copied. kNotFound when `data_dir` has no database,
// kAlreadyExists when `output` exists, kDataLoss when a referenced frame
// object is missing or corrupt, kIoError for the disks.
StatusOr<BackupSummary> Backup(const std::filesystem::path& data_dir,
                               const std::filesystem::path& output);

struct RestoreSummary {
  int backup_schema_version = 0;  // As backed up.
  int schema_version = 0;         // After the restore (migrated).
  int64_t frames = 0;
  int64_t uploads = 0;
  std::string rfsurvey_version;  // Of the rfsurvey that wrote the backup.
};

// Restores the backup `input` into `data_dir`, which must not exist or be
// an empty directory; the files are unpacked beside it and renamed into
// place only when all of them checked out, so a failed restore leaves
// nothing. Then the database is opened, which migrates a backup of an older
// schema to this build's. Refuses (kFailedPrecondition) a backup of a newer
// schema than this build knows, naming both versions; kInvalidArgument for
// a file that is not such a backup (unknown or unsafe members, links, a
// missing backup.json or database); kDataLoss for a frame object that does
// not match its name, a truncated tar, or a database whose integrity check
// fails or that refers to frame objects the backup lacks.
StatusOr<RestoreSummary> Restore(const std::filesystem::path& input,
                                 const std::filesystem::path& data_dir);

}  // namespace rfs::server::backup

#endif  // RFS_SERVER_BACKUP_BACKUP_H_
