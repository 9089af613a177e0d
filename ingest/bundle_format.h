#ifndef RFS_INGEST_BUNDLE_FORMAT_H_
#define RFS_INGEST_BUNDLE_FORMAT_H_

#include <optional>
#include <string>
#include <string_view>

#include "core/ids.h"

namespace rfs::ingest {

// Member names of bundle format v1 (docs/bundle-format.md) that are not
// record streams; the streams' members, headers and bounds are in the stream
// table (core/streams.h). Writer and reader share them so the two cannot
// drift apart.
inline constexpr std::string_view kManifestMember = "manifest.json";
inline constexpr std::string_view kLandmarksMember = "landmarks.json";
inline constexpr std::string_view kRgbDir = "rgb/";
inline constexpr std::string_view kDepthDir = "depth/";

// manifest.json and landmarks.json may nest arrays and objects this deep.
inline constexpr int kMaxJsonDepth = 64;

// One entry of landmarks.json: the QR code's text (which encodes its pose) and
// its printed size.
struct LandmarkEntry {
  std::string text;              // "i001 x4.6 y0.6 t-90"
  std::optional<double> size_m;  // Side of the printed code, for PnP.
  friend bool operator==(const LandmarkEntry&, const LandmarkEntry&) = default;
};

}  // namespace rfs::ingest

#endif  // RFS_INGEST_BUNDLE_FORMAT_H_
