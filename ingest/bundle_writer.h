#ifndef RFS_INGEST_BUNDLE_WRITER_H_
#define RFS_INGEST_BUNDLE_WRITER_H_

#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/records.h"
#include "core/status.h"
#include "core/streams.h"
#include "ingest/bundle_format.h"
#include "ingest/internal/stream_rows.h"
#include "ingest/manifest.h"

namespace rfs::ingest {

struct BundleWriterOptions {
  // zstd-compress the tar (".tar.zst"); a plain tar is faster to write and to
  // ingest.
  bool zstd = false;
  int zstd_level = 3;
  // Where members are staged before the tar is written (they must be hashed for
  // the manifest, which comes first). Empty: a folder beside the output file.
  std::filesystem::path staging_dir;
};

// Writes a survey bundle (format v1). Streams go to staged files as they are
// written, so memory stays bounded however long the survey; Finish() writes the
// tar with manifest.json first, then every member in a fixed order with fixed
// metadata (mtime 0, uid 0, mode 0644), so the same content always gives the
// same bytes. The output appears atomically (written to a temporary name, then
// renamed). Not thread-safe.
class BundleWriter {
 public:
  // `manifest.files` is ignored: the writer fills it. InvalidArgument when the
  // survey id is bad.
  static StatusOr<std::unique_ptr<BundleWriter>> Create(
      const std::filesystem::path& output,
      Manifest manifest,
      const BundleWriterOptions& options = {});
  ~BundleWriter();

  // Appends stream S's records (core/streams.h) as rows of its member.
  // Times must not decrease across calls, nor repeat where the stream forbids
  // it, and every row must pass the checks the reader applies: the writer
  // refuses (kInvalidArgument naming member and field) what the reader would.
  template <streams::Stream S>
  Status Write(std::span<const typename S::Record> records);
  Status WriteLandmarks(std::span<const LandmarkEntry> landmarks);

  // Adds an RGB-D frame from encoded images: `rgb` is JPEG or PNG
  // (`rgb_extension` "jpg" or "png"), `depth` a 16-bit PNG. Named
  // rgb/NNNNNN.ext and depth/NNNNNN.png by frame index.
  Status AddFrame(Time t,
                  std::string_view rgb,
                  std::string_view rgb_extension,
                  std::string_view depth_png);
  // The same from image files on disk (importers), copied without loading them
  // whole.
  Status AddFrameFiles(Time t,
                       const std::filesystem::path& rgb_file,
                       const std::filesystem::path& depth_file);

  // Writes the bundle and returns its manifest (with the file list). The writer
  // is spent afterwards; staging files are removed whether it succeeds or not.
  StatusOr<Manifest> Finish();

  int64_t frame_count() const;

 private:
  struct Impl;
  // Appends formatted rows to the member, created with `header` on first use;
  // `times` are the records' times, checked against the previous call's.
  Status AppendRows(std::string_view member,
                    std::string_view header,
                    bool equal_times_allowed,
                    std::span<const Time> times,
                    std::string_view rows);
  explicit BundleWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

template <streams::Stream S>
Status BundleWriter::Write(std::span<const typename S::Record> records) {
  std::string out;
  std::vector<Time> times;
  times.reserve(records.size());
  auto add = [&](const typename S::Row& row) -> Status {
    if (auto bad = internal::ValidateRow<S>(row)) {
      return InvalidArgumentError(bad->message,
                                  std::string(S::kMember) + ":" + bad->field);
    }
    internal::FormatRow<S>(row, out);
    return Status::Ok();
  };
  for (const auto& r : records) {
    times.push_back(r.t);
    if constexpr (streams::GroupedStream<S>) {
      typename S::Record seen{r.t, {}};
      for (const auto& item : S::Items(r)) {
        if (auto bad = S::CheckItem(seen, item)) {
          return InvalidArgumentError(
              bad->message, std::string(S::kMember) + ":" + bad->field);
        }
        S::Items(seen).push_back(item);
        RFS_RETURN_IF_ERROR(add(S::ToRow(r.t, item)));
      }
    } else {
      RFS_RETURN_IF_ERROR(add(S::ToRow(r)));
    }
  }
  return AppendRows(
      S::kMember,
      internal::HeaderOf<S>() + "\n",
      streams::EqualTimesAllowed<S>() && !streams::GroupedStream<S>,
      times,
      out);
}

}  // namespace rfs::ingest

#endif  // RFS_INGEST_BUNDLE_WRITER_H_
