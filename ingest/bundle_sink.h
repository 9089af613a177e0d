#ifndef RFS_INGEST_BUNDLE_SINK_H_
#define RFS_INGEST_BUNDLE_SINK_H_

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>

#include "core/status.h"
#include "core/stream_traits.h"
#include "ingest/bundle_format.h"
#include "ingest/manifest.h"

namespace rfs::ingest {

// One batch of a stream's records as the reader hands them over.
// `first_index` is the position of the first of them in the stream, from 0
// (a frame's index is its row's).
template <streams::Stream S>
struct RecordBatch {
  std::span<const typename S::Record> records;
  int64_t first_index = 0;
};

// The part of a sink that takes stream S. A sink derives from the
// StreamSink<S> of every stream it wants; the others' records pass it by.
template <streams::Stream S>
class StreamSink {
 public:
  virtual ~StreamSink() = default;
  virtual Status OnRecords(const RecordBatch<S>& batch) = 0;
};

// Receives a bundle's content while it is read, in member order. A sink must
// treat everything as provisional until ReadBundle returns ok with a clean
// report: checksums are only known at the end of each member, and later members
// may be bad (the storage sink writes inside one transaction and commits only
// then). Returning an error from a callback stops the read with that error.
class BundleSink {
 public:
  virtual ~BundleSink() = default;
  virtual Status OnManifest(const Manifest&) { return Status::Ok(); }
  virtual Status OnLandmarks(std::span<const LandmarkEntry>) {
    return Status::Ok();
  }
  // An image member whose size and SHA-256 matched the manifest. With a spool
  // dir, `spooled_file` holds its bytes and the sink may move it away;
  // otherwise it is empty.
  virtual Status OnBlob(const std::string& /*member*/,
                        const std::string& /*sha256*/,
                        uint64_t /*size_bytes*/,
                        const std::filesystem::path& /*spooled_file*/) {
    return Status::Ok();
  }
};

// Hands `batch` to `sink` if it takes stream S.
template <streams::Stream S>
Status Deliver(BundleSink& sink, const RecordBatch<S>& batch) {
  if (auto* taker = dynamic_cast<StreamSink<S>*>(&sink))
    return taker->OnRecords(batch);
  return Status::Ok();
}

}  // namespace rfs::ingest

#endif  // RFS_INGEST_BUNDLE_SINK_H_
