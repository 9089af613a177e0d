#include "storage/frame_store.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <random>
#include <system_error>
#include <utility>
#include <vector>

#include "storage/sha256.h"

namespace rfs::storage {
namespace {

namespace fs = std::filesystem;

// SQLite refuses values above 1e9 bytes (SQLITE_MAX_LENGTH); images are far
// smaller, so anything larger is refused before it is read into memory.
constexpr uint64_t kMaxObjectBytes = 1'000'000'000;
constexpr size_t kCopyChunkBytes = 1 << 20;

Status ErrnoStatus(int err, std::string_view what, const fs::path& path) {
  std::string message = std::string(what) + ": " + std::strerror(err);
  if (err == ENOENT) return NotFoundError(std::move(message), path.string());
  if (err == ENOSPC || err == EDQUOT)
    return ResourceExhaustedError(std::move(message), path.string());
  return IoError(std::move(message), path.string());
}

Status CheckKey(const std::string& sha256) {
  if (IsSha256Hex(sha256)) return Status::Ok();
  return InvalidArgumentError(
      "frame store key must be 64 lower-case hex digits (a SHA-256), got '" +
      sha256.substr(0, 80) + "'");
}

Status HashMismatch(const std::string& expected,
                    const std::string& actual,
                    std::string context) {
  return DataLossError("content hashes to " + actual + ", not to its key " +
                           expected + "; refused",
                       std::move(context));
}

// An owned file descriptor.
class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }
  bool valid() const { return fd_ >= 0; }
  // Closes now and reports the error close() may carry (NFS reports write
  // errors there).
  Status Close(const fs::path& path) {
    const int fd = std::exchange(fd_, -1);
    if (fd >= 0 && ::close(fd) != 0) return ErrnoStatus(errno, "close", path);
    return Status::Ok();
  }

 private:
  int fd_;
};

Status WriteAll(int fd, std::string_view bytes, const fs::path& path) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return ErrnoStatus(errno, "write", path);
    }
    bytes.remove_prefix(static_cast<size_t>(n));
  }
  return Status::Ok();
}

// Reads up to `size` bytes; fewer only at end of file.
StatusOr<size_t> ReadSome(int fd, char* data, size_t size, const fs::path& p) {
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::read(fd, data + done, size - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return ErrnoStatus(errno, "read", p);
    }
    if (n == 0) break;
    done += static_cast<size_t>(n);
  }
  return done;
}

Status FsyncPath(const fs::path& path, bool directory) {
  Fd fd(::open(path.c_str(),
               O_RDONLY | O_CLOEXEC | (directory ? O_DIRECTORY : 0)));
  if (!fd.valid()) return ErrnoStatus(errno, "open for fsync", path);
  if (::fsync(fd.get()) != 0) return ErrnoStatus(errno, "fsync", path);
  return fd.Close(path);
}

StatusOr<std::string> ReadWholeFile(const fs::path& path) {
  Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (!fd.valid()) return ErrnoStatus(errno, "open", path);
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0) return ErrnoStatus(errno, "fstat", path);
  if (!S_ISREG(st.st_mode))
    return InvalidArgumentError("not a regular file", path.string());
  const auto size = static_cast<uint64_t>(st.st_size);
  if (size > kMaxObjectBytes) {
    return ResourceExhaustedError(
        "file of " + std::to_string(size) +
            " bytes exceeds the frame store limit of " +
            std::to_string(kMaxObjectBytes),
        path.string());
  }
  std::string out(size, '\0');
  RFS_ASSIGN_OR_RETURN(const size_t n,
                       ReadSome(fd.get(), out.data(), out.size(), path));
  if (n != size) return IoError("file shrank while being read", path.string());
  // A file that grew while being read is read again by nobody: refuse it.
  char extra = 0;
  RFS_ASSIGN_OR_RETURN(const size_t more, ReadSome(fd.get(), &extra, 1, path));
  if (more != 0) return IoError("file grew while being read", path.string());
  return out;
}

// Whether `path` exists; errors other than "absent" are reported.
StatusOr<bool> Exists(const fs::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) return true;
  if (errno == ENOENT) return false;
  return ErrnoStatus(errno, "stat", path);
}

// The size of a regular file, or -1 when it cannot be stat'ed.
int64_t SizeOf(const fs::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return -1;
  return static_cast<int64_t>(st.st_size);
}

// Creates `dir` unless it exists. A new directory's entry in its parent is
// synced (unless a batch syncs everything at its end): an object inside it is
// durable only once that entry is.
Status MakeDirectory(const fs::path& dir, bool sync_parent) {
  if (::mkdir(dir.c_str(), 0755) == 0) {
    return sync_parent ? FsyncPath(dir.parent_path(), /*directory=*/true)
                       : Status::Ok();
  }
  if (errno == EEXIST) return Status::Ok();
  return ErrnoStatus(errno, "create directory", dir);
}

std::string RandomHex() {
  thread_local std::mt19937_64 rng(std::random_device{}());
  static constexpr char kHex[] = "0123456789abcdef";
  uint64_t bits = rng();
  std::string out(16, '0');
  for (char& c : out) {
    c = kHex[bits & 0xf];
    bits >>= 4;
  }
  return out;
}

// Marks an object that a put found already stored as wanted now: the
// garbage collector measures its grace period from this time.
Status Refresh(const fs::path& object) {
  if (::utimensat(AT_FDCWD, object.c_str(), nullptr, 0) != 0)
    return ErrnoStatus(errno, "touch", object);
  return Status::Ok();
}

}  // namespace

// ---------------------------------------------------------------------------
// FileFrameStore

FileFrameStore::FileFrameStore(fs::path root) : root_(std::move(root)) {}

StatusOr<fs::path> FileFrameStore::ObjectPath(const std::string& sha256) const {
  RFS_RETURN_IF_ERROR(CheckKey(sha256));
  return root_ / sha256.substr(0, 2) / sha256.substr(2, 2) / sha256;
}

fs::path FileFrameStore::TempPath() const {
  static std::atomic<uint64_t> counter{0};
  return root_ / "tmp" /
         (std::to_string(::getpid()) + "-" + std::to_string(counter++) + "-" +
          RandomHex() + ".tmp");
}

Status FileFrameStore::EnsureDirectories(const fs::path& object_dir) {
  // Directories are never removed, so one that was made or seen stays; the
  // cache saves three mkdir calls per object.
  {
    std::lock_guard lock(known_dirs_mu_);
    if (known_dirs_.contains(object_dir.string())) return Status::Ok();
  }
  std::error_code ec;
  fs::create_directories(root_, ec);
  if (ec) return ErrnoStatus(ec.value(), "create directory", root_);
  for (const fs::path& dir :
       {root_ / "tmp", object_dir.parent_path(), object_dir}) {
    RFS_RETURN_IF_ERROR(MakeDirectory(dir, /*sync_parent=*/!batch_));
  }
  std::lock_guard lock(known_dirs_mu_);
  known_dirs_.insert(object_dir.string());
  return Status::Ok();
}

Status FileFrameStore::Publish(const fs::path& temp, const fs::path& object) {
  if (::rename(temp.c_str(), object.c_str()) != 0) {
    const Status s = ErrnoStatus(errno, "rename into the store", object);
    ::unlink(temp.c_str());
    return s;
  }
  if (batch_) return Status::Ok();
  return FsyncPath(object.parent_path(), /*directory=*/true);
}

Status FileFrameStore::EndBatch() {
  if (!batch_) return Status::Ok();
  batch_ = false;
  std::error_code ec;
  fs::create_directories(root_, ec);
  Fd fd(::open(root_.c_str(), O_RDONLY | O_CLOEXEC | O_DIRECTORY));
  if (!fd.valid()) return ErrnoStatus(errno, "open for syncfs", root_);
  if (::syncfs(fd.get()) != 0) return ErrnoStatus(errno, "syncfs", root_);
  return fd.Close(root_);
}

StatusOr<bool> FileFrameStore::PutBytes(const std::string& sha256,
                                        std::string_view bytes) {
  RFS_ASSIGN_OR_RETURN(const fs::path object, ObjectPath(sha256));
  const std::string actual = Sha256Hex(bytes);
  if (actual != sha256) return HashMismatch(sha256, actual, "PutBytes");
  RFS_ASSIGN_OR_RETURN(const bool present, Exists(object));
  if (present) {
    RFS_RETURN_IF_ERROR(Refresh(object));
    return false;
  }
  RFS_RETURN_IF_ERROR(EnsureDirectories(object.parent_path()));
  const fs::path temp = TempPath();
  Fd fd(::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644));
  if (!fd.valid()) return ErrnoStatus(errno, "create temporary file", temp);
  Status s = WriteAll(fd.get(), bytes, temp);
  if (s.ok() && ::fsync(fd.get()) != 0) s = ErrnoStatus(errno, "fsync", temp);
  if (Status c = fd.Close(temp); s.ok()) s = c;
  if (!s.ok()) {
    ::unlink(temp.c_str());
    return s;
  }
  RFS_RETURN_IF_ERROR(Publish(temp, object));
  return true;
}

StatusOr<bool> FileFrameStore::PutFile(const std::string& sha256,
                                       const fs::path& file,
                                       bool move) {
  return Put(sha256, file, move, /*hash_known=*/false);
}

StatusOr<bool> FileFrameStore::AdoptHashedFile(const std::string& sha256,
                                               const fs::path& file) {
  return Put(sha256, file, /*move=*/true, /*hash_known=*/true);
}

StatusOr<bool> FileFrameStore::Put(const std::string& sha256,
                                   const fs::path& file,
                                   bool move,
                                   bool hash_known) {
  RFS_ASSIGN_OR_RETURN(const fs::path object, ObjectPath(sha256));
  RFS_ASSIGN_OR_RETURN(const bool source_exists, Exists(file));
  if (!source_exists) return NotFoundError("no such file", file.string());
  RFS_ASSIGN_OR_RETURN(const bool present, Exists(object));

  if (present || move) {
    // Verify first: then either nothing needs writing, or the source itself
    // becomes the object.
    if (!hash_known) {
      RFS_ASSIGN_OR_RETURN(const std::string actual, Sha256OfFile(file));
      if (actual != sha256) return HashMismatch(sha256, actual, file.string());
    }
    // An object of the wrong size was torn by a crash inside a batch (see
    // BeginBatch) and is replaced; one of the right size holds these bytes.
    const bool torn = present && SizeOf(object) != SizeOf(file);
    if (present && !torn) {
      RFS_RETURN_IF_ERROR(Refresh(object));
      if (move && ::unlink(file.c_str()) != 0)
        return ErrnoStatus(errno, "remove the moved file", file);
      return false;
    }
    RFS_RETURN_IF_ERROR(EnsureDirectories(object.parent_path()));
    // The bytes must be on disk before they get the object's name (a batch
    // flushes them all at its end instead).
    if (!batch_) RFS_RETURN_IF_ERROR(FsyncPath(file, /*directory=*/false));
    if (::rename(file.c_str(), object.c_str()) == 0) {
      if (!batch_) {
        RFS_RETURN_IF_ERROR(
            FsyncPath(object.parent_path(), /*directory=*/true));
      }
      return !torn;
    }
    if (errno != EXDEV)
      return ErrnoStatus(errno, "rename into the store", object);
    // Another file system: copy below, then remove the source.
  }

  Fd in(::open(file.c_str(), O_RDONLY | O_CLOEXEC));
  if (!in.valid()) return ErrnoStatus(errno, "open", file);
  RFS_RETURN_IF_ERROR(EnsureDirectories(object.parent_path()));
  const fs::path temp = TempPath();
  Fd out(::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644));
  if (!out.valid()) return ErrnoStatus(errno, "create temporary file", temp);
  Sha256 hash;
  std::vector<char> buffer(kCopyChunkBytes);
  Status s;
  while (s.ok()) {
    auto n = ReadSome(in.get(), buffer.data(), buffer.size(), file);
    if (!n.ok()) {
      s = n.status();
      break;
    }
    if (*n == 0) break;
    hash.Update(buffer.data(), *n);
    s = WriteAll(out.get(), std::string_view(buffer.data(), *n), temp);
  }
  if (s.ok() && !batch_ && ::fsync(out.get()) != 0) {
    s = ErrnoStatus(errno, "fsync", temp);
  }
  if (Status c = out.Close(temp); s.ok()) s = c;
  if (s.ok()) {
    // Hashed while copying, so these are the bytes that will be stored even
    // if the source changes meanwhile.
    const std::string actual = hash.FinalHex();
    if (actual != sha256) s = HashMismatch(sha256, actual, file.string());
  }
  if (!s.ok()) {
    ::unlink(temp.c_str());
    return s;
  }
  RFS_RETURN_IF_ERROR(Publish(temp, object));
  if (move && ::unlink(file.c_str()) != 0)
    return ErrnoStatus(errno, "remove the moved file", file);
  return true;
}

StatusOr<std::string> FileFrameStore::Get(const std::string& sha256) {
  RFS_ASSIGN_OR_RETURN(const fs::path object, ObjectPath(sha256));
  auto bytes = ReadWholeFile(object);
  if (!bytes.ok() && bytes.status().code() == StatusCode::kNotFound)
    return NotFoundError("no frame object " + sha256, root_.string());
  return bytes;
}

StatusOr<bool> FileFrameStore::Contains(const std::string& sha256) {
  RFS_ASSIGN_OR_RETURN(const fs::path object, ObjectPath(sha256));
  return Exists(object);
}

Status FileFrameStore::Remove(const std::string& sha256) {
  RFS_ASSIGN_OR_RETURN(const fs::path object, ObjectPath(sha256));
  if (::unlink(object.c_str()) != 0) {
    if (errno == ENOENT)
      return NotFoundError("no frame object " + sha256, root_.string());
    return ErrnoStatus(errno, "remove", object);
  }
  return Status::Ok();
}

StatusOr<uint64_t> FileFrameStore::TotalBytes() {
  uint64_t total = 0;
  RFS_RETURN_IF_ERROR(ForEachObject([&total](const StoredObject& object) {
    total += object.size_bytes;
    return Status::Ok();
  }));
  return total;
}

Status FileFrameStore::ForEachObject(
    const std::function<Status(const StoredObject&)>& visit) {
  std::error_code ec;
  if (!fs::exists(root_, ec)) return Status::Ok();
  fs::recursive_directory_iterator it(root_, ec);
  if (ec) return ErrnoStatus(ec.value(), "list", root_);
  for (const fs::recursive_directory_iterator end; it != end;
       it.increment(ec)) {
    if (ec) return ErrnoStatus(ec.value(), "list", root_);
    const fs::directory_entry& entry = *it;
    if (it.depth() == 0 && entry.path().filename() == "tmp") {
      it.disable_recursion_pending();
      continue;
    }
    std::string name = entry.path().filename().string();
    if (!entry.is_regular_file(ec) || !IsSha256Hex(name)) continue;
    struct stat st;
    if (::stat(entry.path().c_str(), &st) != 0) {
      if (errno == ENOENT) continue;  // Collected meanwhile.
      return ErrnoStatus(errno, "stat", entry.path());
    }
    RFS_RETURN_IF_ERROR(visit(StoredObject{
        .sha256 = std::move(name),
        .size_bytes = static_cast<uint64_t>(st.st_size),
        .written = Time::FromNs(int64_t{st.st_mtim.tv_sec} * 1'000'000'000 +
                                st.st_mtim.tv_nsec)}));
  }
  if (ec) return ErrnoStatus(ec.value(), "list", root_);
  return Status::Ok();
}

StatusOr<int64_t> FileFrameStore::RemoveStaleTemporaries(Duration min_age) {
  const fs::path tmp = root_ / "tmp";
  std::error_code ec;
  if (!fs::exists(tmp, ec)) return int64_t{0};
  const auto cutoff =
      fs::file_time_type::clock::now() - std::chrono::nanoseconds(min_age.ns());
  int64_t removed = 0;
  fs::directory_iterator it(tmp, ec);
  if (ec) return ErrnoStatus(ec.value(), "list", tmp);
  for (const fs::directory_iterator end; it != end; it.increment(ec)) {
    if (ec) return ErrnoStatus(ec.value(), "list", tmp);
    const fs::path path = it->path();
    const auto written = fs::last_write_time(path, ec);
    if (ec) {
      // Renamed into the store by its writer since the listing.
      if (ec == std::errc::no_such_file_or_directory) continue;
      return ErrnoStatus(ec.value(), "stat", path);
    }
    if (written > cutoff) continue;
    if (::unlink(path.c_str()) == 0) {
      ++removed;
    } else if (errno != ENOENT) {
      return ErrnoStatus(errno, "remove", path);
    }
  }
  if (ec) return ErrnoStatus(ec.value(), "list", tmp);
  return removed;
}

// ---------------------------------------------------------------------------
// SqliteBlobFrameStore

StatusOr<bool> SqliteBlobFrameStore::PutBytes(const std::string& sha256,
                                              std::string_view bytes) {
  RFS_RETURN_IF_ERROR(CheckKey(sha256));
  const std::string actual = Sha256Hex(bytes);
  if (actual != sha256) return HashMismatch(sha256, actual, "PutBytes");
  // ON CONFLICT DO NOTHING covers the key only; any other constraint still
  // fails loudly (unlike INSERT OR IGNORE).
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("INSERT INTO blobs (sha256, size_bytes, data)"
                  " VALUES (?, ?, ?) ON CONFLICT (sha256) DO NOTHING"));
  RFS_RETURN_IF_ERROR(stmt.BindAll(sha256, static_cast<int64_t>(bytes.size())));
  // `bytes` outlives `stmt`. Copying them on bind made the ingest of the
  // benchmark survey 3.6 s instead of 2.3 s (docs/storage.md).
  RFS_RETURN_IF_ERROR(stmt.BindBlobNoCopy(3, bytes));
  RFS_RETURN_IF_ERROR(stmt.Run());
  return db_.Changes() == 1;
}

StatusOr<bool> SqliteBlobFrameStore::PutFile(const std::string& sha256,
                                             const fs::path& file,
                                             bool move) {
  RFS_RETURN_IF_ERROR(CheckKey(sha256));
  RFS_ASSIGN_OR_RETURN(const std::string bytes, ReadWholeFile(file));
  auto added = PutBytes(sha256, bytes);
  if (!added.ok()) return added.status().WithContext(file.string());
  if (move && ::unlink(file.c_str()) != 0)
    return ErrnoStatus(errno, "remove the moved file", file);
  return added;
}

StatusOr<std::string> SqliteBlobFrameStore::Get(const std::string& sha256) {
  RFS_RETURN_IF_ERROR(CheckKey(sha256));
  int64_t rowid = 0;
  {
    RFS_ASSIGN_OR_RETURN(
        Statement stmt,
        db_.Prepare("SELECT rowid FROM blobs WHERE sha256 = ?"));
    RFS_RETURN_IF_ERROR(stmt.Bind(1, sha256));
    RFS_ASSIGN_OR_RETURN(const bool has_row, stmt.Step());
    if (!has_row) return NotFoundError("no frame object " + sha256, "blobs");
    rowid = stmt.ColumnInt64(0);
  }
  // Incremental blob I/O: reading through a SELECT copies each value twice
  // and was 6x slower for 300 KB frames (docs/storage.md).
  auto bytes = db_.ReadBlob("blobs", "data", rowid);
  if (!bytes.ok() && bytes.status().code() == StatusCode::kNotFound)
    return NotFoundError("no frame object " + sha256, "blobs");
  return bytes;
}

StatusOr<bool> SqliteBlobFrameStore::Contains(const std::string& sha256) {
  RFS_RETURN_IF_ERROR(CheckKey(sha256));
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare("SELECT 1 FROM blobs WHERE sha256 = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, sha256));
  return stmt.Step();
}

Status SqliteBlobFrameStore::Remove(const std::string& sha256) {
  RFS_RETURN_IF_ERROR(CheckKey(sha256));
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare("DELETE FROM blobs WHERE sha256 = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, sha256));
  RFS_RETURN_IF_ERROR(stmt.Run());
  if (db_.Changes() == 0)
    return NotFoundError("no frame object " + sha256, "blobs");
  return Status::Ok();
}

StatusOr<uint64_t> SqliteBlobFrameStore::TotalBytes() {
  RFS_ASSIGN_OR_RETURN(
      const int64_t total,
      db_.QueryInt64("SELECT COALESCE(SUM(size_bytes), 0) FROM blobs"));
  return static_cast<uint64_t>(total);
}

Status SqliteBlobFrameStore::ForEachObject(
    const std::function<Status(const StoredObject&)>& visit) {
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare("SELECT sha256, size_bytes FROM blobs"));
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool has_row, stmt.Step());
    if (!has_row) return Status::Ok();
    RFS_RETURN_IF_ERROR(visit(StoredObject{
        .sha256 = std::string(stmt.ColumnText(0)),
        .size_bytes = static_cast<uint64_t>(stmt.ColumnInt64(1))}));
  }
}

}  // namespace rfs::storage
