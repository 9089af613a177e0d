#include "ingest/bundle_writer.h"

#include <archive.h>
#include <archive_entry.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <random>
#include <vector>

#include "core/qr_landmark.h"
#include "core/text.h"
#include "ingest/internal/csv.h"
#include "storage/sha256.h"

namespace rfs::ingest {
namespace {

// A member being staged on disk, hashed as it is written.
struct StagedMember {
  std::string path;
  std::filesystem::path file;
  std::FILE* handle = nullptr;
  storage::Sha256 hash;
  uint64_t size = 0;
  std::optional<Time> last_t;

  Status Append(std::string_view bytes) {
    if (bytes.empty()) return Status::Ok();
    if (std::fwrite(bytes.data(), 1, bytes.size(), handle) != bytes.size()) {
      return IoError("write failed", file.string());
    }
    hash.Update(bytes);
    size += bytes.size();
    return Status::Ok();
  }
};

// The fixed order of members after manifest.json: landmarks, then the
// streams in the table's order; streams from outside the table follow in the
// order they were first written.
std::vector<std::string_view> MemberOrder() {
  std::vector<std::string_view> order = {kLandmarksMember};
  streams::BuiltinStreams::Visit(
      [&order](auto stream) { order.push_back(decltype(stream)::kMember); });
  return order;
}

bool LooksLikePng(std::string_view b) {
  return b.size() >= 8 &&
         b.substr(0, 8) == std::string_view("\x89PNG\r\n\x1a\n", 8);
}
bool LooksLikeJpeg(std::string_view b) {
  return b.size() >= 3 && static_cast<unsigned char>(b[0]) == 0xff &&
         static_cast<unsigned char>(b[1]) == 0xd8 &&
         static_cast<unsigned char>(b[2]) == 0xff;
}

std::string FrameName(int64_t index) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06lld", static_cast<long long>(index));
  return buf;
}

}  // namespace

struct BundleWriter::Impl {
  std::filesystem::path output;
  std::filesystem::path staging;
  bool own_staging = false;
  Manifest manifest;
  BundleWriterOptions options;
  std::map<std::string, std::unique_ptr<StagedMember>, std::less<>> streams;
  std::vector<std::string> stream_creation_order;
  std::vector<std::unique_ptr<StagedMember>>
      images;  // rgb, depth, rgb, depth, ...
  int64_t frames = 0;
  int64_t staged_files = 0;
  bool finished = false;

  ~Impl() { Cleanup(); }

  void Cleanup() {
    for (auto& [name, m] : streams) {
      if (m->handle) std::fclose(m->handle);
      m->handle = nullptr;
    }
    for (auto& m : images) {
      if (m->handle) std::fclose(m->handle);
      m->handle = nullptr;
    }
    std::error_code ec;
    if (own_staging && !staging.empty())
      std::filesystem::remove_all(staging, ec);
  }

  StatusOr<StagedMember*> NewMember(const std::string& path) {
    auto m = std::make_unique<StagedMember>();
    m->path = path;
    m->file = staging / ("m" + std::to_string(staged_files++));
    m->handle = std::fopen(m->file.c_str(), "wb");
    if (m->handle == nullptr)
      return IoError("cannot create staging file", m->file.string());
    StagedMember* raw = m.get();
    if (path.starts_with(kRgbDir) || path.starts_with(kDepthDir)) {
      images.push_back(std::move(m));
    } else {
      streams[path] = std::move(m);
      stream_creation_order.push_back(path);
    }
    return raw;
  }

  // The stream's staged file, created with its header line (ending in a line
  // break) on first use.
  StatusOr<StagedMember*> Stream(std::string_view member,
                                 std::string_view header) {
    auto it = streams.find(member);
    if (it != streams.end()) return it->second.get();
    RFS_ASSIGN_OR_RETURN(StagedMember * m, NewMember(std::string(member)));
    RFS_RETURN_IF_ERROR(m->Append(header));
    return m;
  }

  Status CheckTime(StagedMember* m, Time t, bool strictly_increasing) {
    if (m->last_t &&
        (t < *m->last_t || (strictly_increasing && t == *m->last_t))) {
      return InvalidArgumentError("time " + std::to_string(t.ns()) +
                                      " ns comes after " +
                                      std::to_string(m->last_t->ns()) + " ns",
                                  m->path);
    }
    if (t.ns() < 0) return InvalidArgumentError("negative time", m->path);
    m->last_t = t;
    return Status::Ok();
  }

  Status WriteMemberToArchive(archive* a,
                              const std::string& path,
                              const std::filesystem::path& file,
                              uint64_t size) {
    archive_entry* e = archive_entry_new();
    archive_entry_set_pathname(e, path.c_str());
    archive_entry_set_size(e, static_cast<la_int64_t>(size));
    archive_entry_set_filetype(e, AE_IFREG);
    archive_entry_set_perm(e, 0644);
    archive_entry_set_mtime(e, 0, 0);
    archive_entry_set_uid(e, 0);
    archive_entry_set_gid(e, 0);
    const int r = archive_write_header(a, e);
    archive_entry_free(e);
    if (r != ARCHIVE_OK) {
      return IoError(std::string("tar header: ") + archive_error_string(a),
                     path);
    }
    std::FILE* f = std::fopen(file.c_str(), "rb");
    if (f == nullptr)
      return IoError("cannot reopen staging file", file.string());
    std::vector<char> buf(1 << 20);
    size_t n = 0;
    uint64_t copied = 0;
    while ((n = std::fread(buf.data(), 1, buf.size(), f)) > 0) {
      if (archive_write_data(a, buf.data(), n) != static_cast<la_ssize_t>(n)) {
        std::fclose(f);
        return IoError(std::string("tar data: ") + archive_error_string(a),
                       path);
      }
      copied += n;
    }
    std::fclose(f);
    if (copied != size) return DataLossError("staging file changed size", path);
    return Status::Ok();
  }

  Status WriteBytesToArchive(archive* a,
                             const std::string& path,
                             std::string_view bytes) {
    archive_entry* e = archive_entry_new();
    archive_entry_set_pathname(e, path.c_str());
    archive_entry_set_size(e, static_cast<la_int64_t>(bytes.size()));
    archive_entry_set_filetype(e, AE_IFREG);
    archive_entry_set_perm(e, 0644);
    archive_entry_set_mtime(e, 0, 0);
    const int r = archive_write_header(a, e);
    archive_entry_free(e);
    if (r != ARCHIVE_OK)
      return IoError(std::string("tar header: ") + archive_error_string(a),
                     path);
    if (archive_write_data(a, bytes.data(), bytes.size()) !=
        static_cast<la_ssize_t>(bytes.size())) {
      return IoError(std::string("tar data: ") + archive_error_string(a), path);
    }
    return Status::Ok();
  }
};

BundleWriter::BundleWriter(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}
BundleWriter::~BundleWriter() = default;

StatusOr<std::unique_ptr<BundleWriter>> BundleWriter::Create(
    const std::filesystem::path& output,
    Manifest manifest,
    const BundleWriterOptions& options) {
  RFS_RETURN_IF_ERROR(ValidateSurveyId(manifest.survey_id.value()));
  auto impl = std::make_unique<Impl>();
  impl->output = output;
  impl->options = options;
  manifest.files.clear();
  manifest.format = std::string(kBundleFormatName);
  manifest.format_version = kBundleFormatVersion;
  impl->manifest = std::move(manifest);
  std::error_code ec;
  const auto parent = output.has_parent_path() ? output.parent_path()
                                               : std::filesystem::path(".");
  if (!std::filesystem::is_directory(parent, ec)) {
    return NotFoundError("the output's directory does not exist",
                         parent.string());
  }
  if (options.staging_dir.empty()) {
    std::random_device rd;
    impl->staging = parent / (".rfs-staging-" + output.filename().string() +
                              "-" + std::to_string(rd()));
    impl->own_staging = true;
  } else {
    impl->staging = options.staging_dir;
  }
  std::filesystem::create_directories(impl->staging, ec);
  if (ec)
    return IoError("cannot create staging directory: " + ec.message(),
                   impl->staging.string());
  return std::unique_ptr<BundleWriter>(new BundleWriter(std::move(impl)));
}

int64_t BundleWriter::frame_count() const { return impl_->frames; }

Status BundleWriter::AppendRows(std::string_view member,
                                std::string_view header,
                                bool equal_times_allowed,
                                std::span<const Time> times,
                                std::string_view rows) {
  RFS_ASSIGN_OR_RETURN(StagedMember * m, impl_->Stream(member, header));
  for (const Time t : times) {
    RFS_RETURN_IF_ERROR(impl_->CheckTime(m, t, !equal_times_allowed));
  }
  return m->Append(rows);
}

Status BundleWriter::WriteLandmarks(std::span<const LandmarkEntry> landmarks) {
  if (impl_->streams.contains(kLandmarksMember)) {
    return FailedPreconditionError("landmarks were already written",
                                   std::string(kLandmarksMember));
  }
  std::string out = "{\n  \"landmarks\": [";
  for (size_t i = 0; i < landmarks.size(); ++i) {
    const auto& l = landmarks[i];
    RFS_RETURN_IF_ERROR(ParseQrLandmark(l.text).status().WithContext(
        std::string(kLandmarksMember)));
    out += i == 0 ? "\n" : ",\n";
    // Landmark texts hold only printable ASCII without quotes or backslashes
    // (the codec refuses anything else), so they need no JSON escaping.
    out += "    {\"text\": \"" + l.text + "\"";
    if (l.size_m) out += ", \"size_m\": " + FormatDouble(*l.size_m);
    out += "}";
  }
  out += landmarks.empty() ? "]\n}\n" : "\n  ]\n}\n";
  RFS_ASSIGN_OR_RETURN(StagedMember * m,
                       impl_->NewMember(std::string(kLandmarksMember)));
  return m->Append(out);
}

Status BundleWriter::AddFrame(Time t,
                              std::string_view rgb,
                              std::string_view rgb_extension,
                              std::string_view depth_png) {
  if (rgb_extension == "jpg"
          ? !LooksLikeJpeg(rgb)
          : (rgb_extension == "png" ? !LooksLikePng(rgb) : true)) {
    return InvalidArgumentError("the RGB image is not a " +
                                std::string(rgb_extension) +
                                " (only jpg and png are allowed)");
  }
  if (!LooksLikePng(depth_png))
    return InvalidArgumentError("the depth image is not a PNG");
  RFS_ASSIGN_OR_RETURN(
      StagedMember * frames,
      impl_->Stream(streams::Frames::kMember,
                    internal::HeaderOf<streams::Frames>() + "\n"));
  RFS_RETURN_IF_ERROR(impl_->CheckTime(frames, t, true));
  const std::string name = FrameName(impl_->frames);
  const std::string rgb_path =
      std::string(kRgbDir) + name + "." + std::string(rgb_extension);
  const std::string depth_path = std::string(kDepthDir) + name + ".png";
  RFS_ASSIGN_OR_RETURN(StagedMember * rgb_member, impl_->NewMember(rgb_path));
  RFS_RETURN_IF_ERROR(rgb_member->Append(rgb));
  std::fclose(rgb_member->handle);
  rgb_member->handle = nullptr;
  RFS_ASSIGN_OR_RETURN(StagedMember * depth_member,
                       impl_->NewMember(depth_path));
  RFS_RETURN_IF_ERROR(depth_member->Append(depth_png));
  std::fclose(depth_member->handle);
  depth_member->handle = nullptr;
  ++impl_->frames;
  std::string row;
  internal::FormatRow<streams::Frames>({t, rgb_path, depth_path}, row);
  return frames->Append(row);
}

Status BundleWriter::AddFrameFiles(Time t,
                                   const std::filesystem::path& rgb_file,
                                   const std::filesystem::path& depth_file) {
  auto read = [](const std::filesystem::path& p) -> StatusOr<std::string> {
    std::FILE* f = std::fopen(p.c_str(), "rb");
    if (f == nullptr) return NotFoundError("cannot open image", p.string());
    std::string bytes;
    char buf[1 << 16];
    size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) bytes.append(buf, n);
    const bool failed = std::ferror(f) != 0;
    std::fclose(f);
    if (failed) return IoError("read failed", p.string());
    return bytes;
  };
  // One frame's images are a few hundred kB: reading them whole keeps memory
  // bounded per frame.
  RFS_ASSIGN_OR_RETURN(std::string rgb, read(rgb_file));
  RFS_ASSIGN_OR_RETURN(std::string depth, read(depth_file));
  std::string ext = rgb_file.extension().string();
  if (!ext.empty()) ext.erase(0, 1);
  if (ext == "jpeg") ext = "jpg";
  return AddFrame(t, rgb, ext, depth).WithContext(rgb_file.string());
}

StatusOr<Manifest> BundleWriter::Finish() {
  Impl& impl = *impl_;
  if (impl.finished)
    return FailedPreconditionError("Finish() was already called");
  impl.finished = true;
  Manifest manifest = impl.manifest;
  std::vector<StagedMember*> order;
  const std::vector<std::string_view> known = MemberOrder();
  for (std::string_view name : known) {
    auto it = impl.streams.find(name);
    if (it != impl.streams.end()) order.push_back(it->second.get());
  }
  for (const std::string& name : impl.stream_creation_order) {
    if (std::find(known.begin(), known.end(), name) == known.end())
      order.push_back(impl.streams.at(name).get());
  }
  for (auto& m : impl.images) order.push_back(m.get());
  for (StagedMember* m : order) {
    if (m->handle != nullptr) {
      if (std::fclose(m->handle) != 0) {
        m->handle = nullptr;
        return IoError("close failed", m->file.string());
      }
      m->handle = nullptr;
    }
    manifest.files.push_back({m->path, m->size, m->hash.FinalHex()});
  }
  const std::string manifest_json = ManifestToJson(manifest);

  const std::filesystem::path tmp = impl.output.string() + ".partial";
  archive* a = archive_write_new();
  archive_write_set_format_pax_restricted(a);
  if (impl.options.zstd) {
    archive_write_add_filter_zstd(a);
    const std::string level = std::to_string(impl.options.zstd_level);
    archive_write_set_filter_option(
        a, "zstd", "compression-level", level.c_str());
  }
  // A 64 kB block keeps the writes large without the 10 kB tar default's extra
  // syscalls.
  archive_write_set_bytes_per_block(a, 65536);
  auto fail = [&](Status s) {
    archive_write_free(a);
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    return s;
  };
  if (archive_write_open_filename(a, tmp.c_str()) != ARCHIVE_OK) {
    return fail(
        IoError(std::string("cannot create: ") + archive_error_string(a),
                tmp.string()));
  }
  Status s =
      impl.WriteBytesToArchive(a, std::string(kManifestMember), manifest_json);
  if (!s.ok()) return fail(s);
  for (StagedMember* m : order) {
    s = impl.WriteMemberToArchive(a, m->path, m->file, m->size);
    if (!s.ok()) return fail(s);
  }
  if (archive_write_close(a) != ARCHIVE_OK) {
    return fail(IoError(std::string("close: ") + archive_error_string(a),
                        tmp.string()));
  }
  archive_write_free(a);
  std::error_code ec;
  std::filesystem::rename(tmp, impl.output, ec);
  if (ec)
    return IoError("cannot rename into place: " + ec.message(),
                   impl.output.string());
  impl.Cleanup();
  return manifest;
}

}  // namespace rfs::ingest
