#include "server/backup/backup.h"

#include <archive.h>
#include <archive_entry.h>
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string_view>
#include <vector>

#include "core/time.h"
#include "core/version.h"
#include "server/jobs/ingest_job.h"
#include "storage/data_dir.h"
#include "storage/database.h"
#include "storage/frame_store.h"
#include "storage/schema.h"
#include "storage/sha256.h"
#include "storage/upload_store.h"

namespace rfs::server::backup {
namespace {

namespace fs = std::filesystem;

constexpr std::string_view kFormatName = "rfsurvey-backup";
constexpr std::string_view kManifestName = "backup.json";
constexpr size_t kChunkBytes = 1 << 20;
constexpr int64_t kMaxManifestBytes = 1 << 20;

using ArchivePtr = std::unique_ptr<archive, int (*)(archive*)>;
using EntryPtr = std::unique_ptr<archive_entry, void (*)(archive_entry*)>;

Status ErrnoError(const std::string& what, const fs::path& path) {
  return IoError(what + ": " + std::strerror(errno), path.string());
}

Status ArchiveError(archive* a, const std::string& what, const fs::path& path) {
  const char* message = archive_error_string(a);
  return IoError(what + ": " + (message != nullptr ? message : "?"),
                 path.string());
}

// Removes a folder or file on destruction unless released.
class Cleanup {
 public:
  explicit Cleanup(fs::path path) : path_(std::move(path)) {}
  ~Cleanup() {
    std::error_code ec;
    if (!path_.empty()) fs::remove_all(path_, ec);
  }
  void Release() { path_.clear(); }

 private:
  fs::path path_;
};

Status SyncDirectory(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return ErrnoError("cannot open the directory", dir);
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) return ErrnoError("cannot sync the directory", dir);
  return Status::Ok();
}

// What the snapshot refers to outside itself.
struct SnapshotContents {
  int schema_version = 0;
  std::vector<std::string> frame_keys;
  std::vector<std::string> upload_ids;
};

// The first column of every row of `sql`.
StatusOr<std::vector<std::string>> TextColumn(storage::Database& db,
                                              std::string_view sql) {
  RFS_ASSIGN_OR_RETURN(storage::Statement stmt, db.Prepare(sql));
  std::vector<std::string> out;
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) return out;
    out.emplace_back(stmt.ColumnText(0));
  }
}

StatusOr<SnapshotContents> ReadSnapshot(storage::Database& db) {
  SnapshotContents out;
  RFS_ASSIGN_OR_RETURN(out.schema_version, storage::SchemaVersion(db));
  RFS_ASSIGN_OR_RETURN(
      out.frame_keys,
      TextColumn(db,
                 "SELECT rgb_sha256 FROM frames UNION "
                 "SELECT depth_sha256 FROM frames ORDER BY 1"));
  if (out.schema_version >= 2) {  // Uploads came with version 2.
    RFS_ASSIGN_OR_RETURN(
        out.upload_ids,
        TextColumn(db,
                   "SELECT upload_id FROM uploads WHERE state IN "
                   "('receiving', 'complete') ORDER BY upload_id"));
  }
  return out;
}

struct Member {
  std::string name;  // In the tar.
  fs::path file;
  uint64_t bytes = 0;
  std::string sha256;  // Frame objects: what the bytes must hash to.
};

Status WriteMember(archive* a,
                   const Member& m,
                   const fs::path& output,
                   const std::string* inline_bytes = nullptr) {
  EntryPtr entry(archive_entry_new(), archive_entry_free);
  archive_entry_set_pathname(entry.get(), m.name.c_str());
  archive_entry_set_filetype(entry.get(), AE_IFREG);
  archive_entry_set_perm(entry.get(), 0640);
  archive_entry_set_size(entry.get(), static_cast<la_int64_t>(m.bytes));
  archive_entry_set_mtime(entry.get(), ::time(nullptr), 0);
  if (archive_write_header(a, entry.get()) != ARCHIVE_OK) {
    return ArchiveError(a, "cannot write " + m.name, output);
  }
  if (inline_bytes != nullptr) {
    if (archive_write_data(a, inline_bytes->data(), inline_bytes->size()) !=
        static_cast<la_ssize_t>(inline_bytes->size())) {
      return ArchiveError(a, "cannot write " + m.name, output);
    }
    return Status::Ok();
  }
  std::ifstream in(m.file, std::ios::binary);
  if (!in) return ErrnoError("cannot open", m.file);
  storage::Sha256 hash;
  std::vector<char> buf(kChunkBytes);
  uint64_t left = m.bytes;
  while (left > 0) {
    const size_t n = static_cast<size_t>(std::min<uint64_t>(left, buf.size()));
    in.read(buf.data(), static_cast<std::streamsize>(n));
    if (static_cast<size_t>(in.gcount()) != n) {
      return IoError("shorter than it was a moment ago", m.file.string());
    }
    if (!m.sha256.empty()) hash.Update(buf.data(), n);
    if (archive_write_data(a, buf.data(), n) != static_cast<la_ssize_t>(n)) {
      return ArchiveError(a, "cannot write " + m.name, output);
    }
    left -= n;
  }
  if (!m.sha256.empty() && hash.FinalHex() != m.sha256) {
    return DataLossError("the frame object does not hash to its name",
                         m.file.string());
  }
  return Status::Ok();
}

// The members after the manifest: the database, then uploads, then frames.
StatusOr<std::vector<Member>> ListMembers(const fs::path& root,
                                          const fs::path& snapshot,
                                          const SnapshotContents& contents,
                                          BackupSummary& summary) {
  std::vector<Member> members;
  std::error_code ec;
  summary.database_bytes = fs::file_size(snapshot, ec);
  if (ec) return IoError("cannot stat: " + ec.message(), snapshot.string());
  members.push_back({std::string(storage::DataDir::kDatabaseName),
                     snapshot,
                     summary.database_bytes,
                     ""});
  for (const std::string& id : contents.upload_ids) {
    const fs::path rel = jobs::UploadSpoolPath(id);
    const uint64_t bytes = fs::file_size(root / rel, ec);
    if (ec) {
      ++summary.uploads_missing;  // Ingested and removed since the snapshot.
      continue;
    }
    members.push_back({rel.string(), root / rel, bytes, ""});
    ++summary.uploads;
  }
  storage::FileFrameStore frames(root / "frames");
  for (const std::string& key : contents.frame_keys) {
    RFS_ASSIGN_OR_RETURN(fs::path object, frames.ObjectPath(key));
    const uint64_t bytes = fs::file_size(object, ec);
    if (ec) {
      return DataLossError(
          "frame object " + key + " that the database refers to is missing",
          object.string());
    }
    members.push_back(
        {fs::relative(object, root).string(), object, bytes, key});
    summary.frame_bytes += bytes;
    ++summary.frames;
  }
  return members;
}

nlohmann::json Manifest(const BackupSummary& s) {
  return {{"format", kFormatName},
          {"format_version", kBackupFormatVersion},
          {"rfsurvey_version", std::string(VersionString())},
          {"commit", std::string(GitCommit())},
          {"schema_version", s.schema_version},
          {"created_at", Rfc3339(Now())},
          {"database_bytes", s.database_bytes},
          {"frames", s.frames},
          {"frame_bytes", s.frame_bytes},
          {"uploads", s.uploads}};
}

Status WriteTar(const fs::path& tmp,
                const fs::path& output,
                const std::string& manifest,
                const std::vector<Member>& members) {
  const int fd =
      ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0640);
  if (fd < 0) return ErrnoError("cannot create", tmp);
  ArchivePtr a(archive_write_new(), archive_write_free);
  archive_write_set_format_pax_restricted(a.get());
  archive_write_set_bytes_in_last_block(a.get(), 1);
  if (archive_write_open_fd(a.get(), fd) != ARCHIVE_OK) {
    ::close(fd);
    return ArchiveError(a.get(), "cannot start the tar", output);
  }
  Status s = WriteMember(a.get(),
                         {std::string(kManifestName), {}, manifest.size(), ""},
                         output,
                         &manifest);
  for (size_t i = 0; s.ok() && i < members.size(); ++i) {
    s = WriteMember(a.get(), members[i], output);
  }
  if (s.ok() && archive_write_close(a.get()) != ARCHIVE_OK) {
    s = ArchiveError(a.get(), "cannot finish the tar", output);
  }
  if (s.ok() && ::fsync(fd) != 0) s = ErrnoError("cannot sync", tmp);
  ::close(fd);
  return s;
}

// Where a member of a backup goes, or an error for a name no backup has.
// `sha256` is set for frame objects.
StatusOr<fs::path> MemberPath(const std::string& name, std::string& sha256) {
  sha256.clear();
  if (name == storage::DataDir::kDatabaseName) return fs::path(name);
  constexpr std::string_view kUploads = "spool/uploads/";
  constexpr std::string_view kPart = ".part";
  if (name.starts_with(kUploads) && name.ends_with(kPart)) {
    const std::string id = name.substr(
        kUploads.size(), name.size() - kUploads.size() - kPart.size());
    if (storage::IsUploadId(id)) return jobs::UploadSpoolPath(id);
  }
  // frames/ab/cd/<sha256>, the fan-out taken from the key itself.
  constexpr std::string_view kFrames = "frames/";
  if (name.starts_with(kFrames) && name.size() == kFrames.size() + 6 + 64) {
    const std::string key = name.substr(kFrames.size() + 6);
    if (storage::IsSha256Hex(key) &&
        name.substr(kFrames.size(), 6) ==
            key.substr(0, 2) + "/" + key.substr(2, 2) + "/") {
      sha256 = key;
      return fs::path(name);
    }
  }
  return InvalidArgumentError("not a member of an rfsurvey backup", name);
}

Status CheckManifest(const std::string& text, RestoreSummary& summary) {
  const auto m = nlohmann::json::parse(text, nullptr, false);
  if (m.is_discarded() || !m.is_object() ||
      m.value("format", "") != kFormatName || !m.contains("format_version") ||
      !m["format_version"].is_number_integer() ||
      !m.contains("schema_version") ||
      !m["schema_version"].is_number_integer()) {
    return InvalidArgumentError("not an rfsurvey backup manifest",
                                std::string(kManifestName));
  }
  summary.rfsurvey_version = m.value("rfsurvey_version", "?");
  summary.backup_schema_version = m["schema_version"].get<int>();
  const std::string mine(VersionString());
  if (m["format_version"].get<int>() > kBackupFormatVersion) {
    return FailedPreconditionError(
        "the backup is in format version " +
        std::to_string(m["format_version"].get<int>()) + " of rfsurvey " +
        summary.rfsurvey_version + "; this rfsurvey (" + mine +
        ") reads version " + std::to_string(kBackupFormatVersion) +
        ": restore it with rfsurvey " + summary.rfsurvey_version + " or newer");
  }
  if (summary.backup_schema_version > storage::LatestSchemaVersion()) {
    return FailedPreconditionError(
        "the backup holds a database of schema version " +
        std::to_string(summary.backup_schema_version) +
        ", written by rfsurvey " + summary.rfsurvey_version +
        "; this rfsurvey (" + mine + ") knows schema versions up to " +
        std::to_string(storage::LatestSchemaVersion()) +
        ": restore it with rfsurvey " + summary.rfsurvey_version + " or newer");
  }
  return Status::Ok();
}

// Writes the entry's data to `file`, hashing it when `sha256` is set.
Status ExtractMember(archive* a,
                     const fs::path& file,
                     const std::string& sha256,
                     const fs::path& input) {
  std::error_code ec;
  fs::create_directories(file.parent_path(), ec);
  if (ec)
    return IoError("cannot create: " + ec.message(),
                   file.parent_path().string());
  const int fd =
      ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0640);
  if (fd < 0) return ErrnoError("cannot create", file);
  storage::Sha256 hash;
  std::vector<char> buf(kChunkBytes);
  Status s = Status::Ok();
  while (s.ok()) {
    const la_ssize_t n = archive_read_data(a, buf.data(), buf.size());
    if (n < 0) {
      const char* message = archive_error_string(a);
      s = DataLossError(std::string("truncated or corrupt: ") +
                            (message != nullptr ? message : "?"),
                        input.string());
      break;
    }
    if (n == 0) break;
    if (!sha256.empty()) hash.Update(buf.data(), static_cast<size_t>(n));
    for (la_ssize_t done = 0; done < n;) {
      const ssize_t w =
          ::write(fd, buf.data() + done, static_cast<size_t>(n - done));
      if (w < 0) {
        s = ErrnoError("cannot write", file);
        break;
      }
      done += w;
    }
  }
  if (s.ok() && ::fsync(fd) != 0) s = ErrnoError("cannot sync", file);
  ::close(fd);
  if (s.ok() && !sha256.empty() && hash.FinalHex() != sha256) {
    s = DataLossError("the frame object does not match its name",
                      input.string() + ": " + file.filename().string());
  }
  return s;
}

// Unpacks every member into `dir`, checking names, types and frame hashes.
Status Unpack(const fs::path& input,
              const fs::path& dir,
              RestoreSummary& summary,
              std::set<std::string>& frame_keys) {
  ArchivePtr a(archive_read_new(), archive_read_free);
  archive_read_support_format_tar(a.get());
  archive_read_support_filter_all(a.get());
  if (archive_read_open_filename(a.get(), input.c_str(), kChunkBytes) !=
      ARCHIVE_OK) {
    return ArchiveError(a.get(), "cannot open the backup", input);
  }
  std::set<std::string> seen;
  bool manifest = false;
  while (true) {
    archive_entry* entry = nullptr;
    const int rc = archive_read_next_header(a.get(), &entry);
    if (rc == ARCHIVE_EOF) break;
    if (rc != ARCHIVE_OK) {
      const char* message = archive_error_string(a.get());
      return DataLossError(std::string("truncated or corrupt tar: ") +
                               (message != nullptr ? message : "?"),
                           input.string());
    }
    const std::string name = archive_entry_pathname(entry) != nullptr
                                 ? archive_entry_pathname(entry)
                                 : "";
    const std::string where = input.string() + ": " + name;
    if (archive_entry_filetype(entry) != AE_IFREG) {
      return InvalidArgumentError(
          "not a regular file (links, folders and "
          "devices are refused)",
          where);
    }
    if (!seen.insert(name).second) {
      return InvalidArgumentError("appears twice", where);
    }
    if (!manifest) {
      if (name != kManifestName ||
          archive_entry_size(entry) > kMaxManifestBytes) {
        return InvalidArgumentError(
            "not an rfsurvey backup: the first member must be " +
                std::string(kManifestName),
            where);
      }
      std::string text(static_cast<size_t>(archive_entry_size(entry)), '\0');
      if (archive_read_data(a.get(), text.data(), text.size()) !=
          static_cast<la_ssize_t>(text.size())) {
        return DataLossError("truncated", where);
      }
      RFS_RETURN_IF_ERROR(CheckManifest(text, summary));
      manifest = true;
      continue;
    }
    std::string sha256;
    auto rel = MemberPath(name, sha256);
    if (!rel.ok()) return rel.status().WithContext(input.string());
    RFS_RETURN_IF_ERROR(ExtractMember(a.get(), dir / *rel, sha256, input));
    if (!sha256.empty()) frame_keys.insert(sha256);
    if (name.starts_with("spool/")) ++summary.uploads;
  }
  if (!manifest) {
    return InvalidArgumentError("an empty file is not a backup",
                                input.string());
  }
  if (!seen.contains(storage::DataDir::kDatabaseName)) {
    return InvalidArgumentError("the backup holds no database", input.string());
  }
  summary.frames = static_cast<int64_t>(frame_keys.size());
  return Status::Ok();
}

// Opens the unpacked directory (migrating an older schema) and checks the
// database and its references to frame objects.
Status OpenAndCheck(const fs::path& dir,
                    const std::set<std::string>& frame_keys,
                    RestoreSummary& summary) {
  RFS_ASSIGN_OR_RETURN(storage::DataDir data,
                       storage::DataDir::Open(dir, /*create=*/false));
  RFS_ASSIGN_OR_RETURN(storage::Statement check,
                       data.db().Prepare("PRAGMA integrity_check"));
  RFS_ASSIGN_OR_RETURN(const bool row, check.Step());
  const std::string verdict(row ? check.ColumnText(0) : "");
  if (verdict != "ok") {
    return DataLossError("the database fails its integrity check: " + verdict,
                         storage::DataDir::kDatabaseName);
  }
  RFS_ASSIGN_OR_RETURN(SnapshotContents contents, ReadSnapshot(data.db()));
  summary.schema_version = contents.schema_version;
  for (const std::string& key : contents.frame_keys) {
    if (!frame_keys.contains(key)) {
      return DataLossError("the database refers to frame object " + key +
                               ", which the backup lacks",
                           storage::DataDir::kDatabaseName);
    }
  }
  return Status::Ok();
}

}  // namespace

StatusOr<BackupSummary> Backup(const fs::path& data_dir,
                               const fs::path& output) {
  std::error_code ec;
  if (fs::exists(output, ec)) {
    return AlreadyExistsError("the backup file exists; name a new one",
                              output.string());
  }
  if (!fs::exists(data_dir / storage::DataDir::kDatabaseName, ec)) {
    return NotFoundError("not an rfsurvey data directory (no " +
                             std::string(storage::DataDir::kDatabaseName) + ")",
                         data_dir.string());
  }
  const fs::path parent =
      output.parent_path().empty() ? fs::path(".") : output.parent_path();
  const std::string tag = ".tmp-" + std::to_string(::getpid());
  const fs::path staging = parent / ("." + output.filename().string() + tag);
  fs::create_directories(staging, ec);
  if (ec) return IoError("cannot create: " + ec.message(), staging.string());
  Cleanup remove_staging(staging);

  // The snapshot, then what it refers to. The live database is read as it
  // is: a backup never migrates it.
  storage::OpenOptions source_options;
  source_options.create_if_missing = false;
  source_options.migrate = false;
  const fs::path snapshot = staging / storage::DataDir::kDatabaseName;
  {
    RFS_ASSIGN_OR_RETURN(
        storage::Database source,
        storage::Database::Open(data_dir / storage::DataDir::kDatabaseName,
                                source_options));
    RFS_RETURN_IF_ERROR(source.BackupTo(snapshot));
  }
  SnapshotContents contents;
  {
    storage::OpenOptions o = source_options;
    o.synchronous = storage::OpenOptions::Synchronous::kFull;
    RFS_ASSIGN_OR_RETURN(storage::Database db,
                         storage::Database::Open(snapshot, o));
    RFS_ASSIGN_OR_RETURN(contents, ReadSnapshot(db));
    RFS_RETURN_IF_ERROR(db.Exec("PRAGMA journal_mode=DELETE"));
  }
  BackupSummary summary;
  summary.schema_version = contents.schema_version;
  RFS_ASSIGN_OR_RETURN(std::vector<Member> members,
                       ListMembers(data_dir, snapshot, contents, summary));

  const fs::path tmp =
      parent / ("." + output.filename().string() + tag + ".tar");
  Cleanup remove_tmp(tmp);
  RFS_RETURN_IF_ERROR(
      WriteTar(tmp, output, Manifest(summary).dump(2), members));
  if (::rename(tmp.c_str(), output.c_str()) != 0) {
    return ErrnoError("cannot rename the finished backup", output);
  }
  remove_tmp.Release();
  RFS_RETURN_IF_ERROR(SyncDirectory(parent));
  return summary;
}

StatusOr<RestoreSummary> Restore(const fs::path& input,
                                 const fs::path& data_dir) {
  std::error_code ec;
  if (fs::exists(data_dir, ec) &&
      (!fs::is_directory(data_dir, ec) || !fs::is_empty(data_dir, ec))) {
    return FailedPreconditionError(
        "the data directory is not empty: restore into a new directory (or "
        "move this one away first)",
        data_dir.string());
  }
  const fs::path target = fs::absolute(data_dir, ec);
  fs::create_directories(target.parent_path(), ec);
  if (ec) {
    return IoError("cannot create: " + ec.message(),
                   target.parent_path().string());
  }
  const fs::path tmp =
      target.parent_path() / ("." + target.filename().string() + ".restoring-" +
                              std::to_string(::getpid()));
  fs::remove_all(tmp, ec);
  fs::create_directory(tmp, ec);
  if (ec) return IoError("cannot create: " + ec.message(), tmp.string());
  Cleanup remove_tmp(tmp);

  RestoreSummary summary;
  std::set<std::string> frame_keys;
  RFS_RETURN_IF_ERROR(Unpack(input, tmp, summary, frame_keys));
  RFS_RETURN_IF_ERROR(OpenAndCheck(tmp, frame_keys, summary));
  RFS_RETURN_IF_ERROR(SyncDirectory(tmp));
  // rename(2) replaces an empty directory.
  if (::rename(tmp.c_str(), target.c_str()) != 0) {
    return ErrnoError("cannot move the restored directory into place", target);
  }
  remove_tmp.Release();
  RFS_RETURN_IF_ERROR(SyncDirectory(target.parent_path()));
  return summary;
}

}  // namespace rfs::server::backup
