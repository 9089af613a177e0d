#ifndef RFS_SERVER_HTTP_RANGES_H_
#define RFS_SERVER_HTTP_RANGES_H_

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/http/httplib_include.h"

namespace rfs::server::http {

// An inclusive byte range of a representation.
struct ByteRange {
  uint64_t first = 0;
  uint64_t last = 0;
  uint64_t size() const { return last - first + 1; }
  friend bool operator==(const ByteRange&, const ByteRange&) = default;
};

// What a Range header asks of a representation of `size` bytes.
struct RangePlan {
  enum class Outcome {
    kFull,           // Ignore the header: 200 with the whole representation.
    kPartial,        // 206 with `parts`.
    kUnsatisfiable,  // 416: no range overlaps the representation.
  };
  Outcome outcome = Outcome::kFull;
  // Sorted, disjoint and not adjacent: overlapping and adjacent ranges are
  // coalesced, so the parts together are never larger than the
  // representation.
  std::vector<ByteRange> parts;
};

// Plans the answer to `header` (RFC 9110 section 14.1.2: "bytes=" then
// first-last, first- or -suffix, comma-separated). A header that is not
// well formed or not in bytes is ignored (kFull), as the RFC allows; so is
// one whose parts, after coalescing, number more than `max_parts`. (How
// many ranges a header can list is bounded by the request head's size.)
RangePlan PlanRanges(std::string_view header,
                     uint64_t size,
                     size_t max_parts = 8);

// Answers a GET's Range on a 200 response with a string body: 206 with
// Content-Range (one part) or multipart/byteranges (several), or the
// response unchanged. `if_range`, when given, must equal the response's
// ETag for the range to apply. True when no range is satisfiable: the
// response then has status 416 and "Content-Range: bytes */SIZE", and the
// caller writes its error body.
bool ApplyRanges(const std::optional<std::string>& range,
                 const std::optional<std::string>& if_range,
                 httplib::Response& res);

}  // namespace rfs::server::http

#endif  // RFS_SERVER_HTTP_RANGES_H_
