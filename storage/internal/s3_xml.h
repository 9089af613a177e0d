#ifndef RFS_STORAGE_INTERNAL_S3_XML_H_
#define RFS_STORAGE_INTERNAL_S3_XML_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "core/time.h"

namespace rfs::storage::internal {

// The XML documents of the S3 REST API that the client reads, parsed with
// expat. Unknown elements are ignored (servers add their own); a document
// that is not well-formed, or whose root element is not the expected one, is
// kInternal naming the element or expat's error and line.

// <Error><Code>..</Code><Message>..</Message></Error>. Empty fields when the
// body is empty or not an S3 error document (a proxy's HTML page).
struct S3ErrorBody {
  std::string code;
  std::string message;
};
S3ErrorBody ParseS3ErrorBody(std::string_view xml);

struct S3ListedObject {
  std::string key;
  uint64_t size_bytes = 0;
  Time last_modified;
  std::string etag;
};

// One page of ListObjectsV2 (<ListBucketResult>).
struct S3ListPage {
  std::vector<S3ListedObject> objects;
  bool is_truncated = false;
  std::string next_continuation_token;
};
StatusOr<S3ListPage> ParseListObjectsV2(std::string_view xml);

// The UploadId of <InitiateMultipartUploadResult>.
StatusOr<std::string> ParseInitiateMultipartUpload(std::string_view xml);

// CompleteMultipartUpload can answer 200 and still fail: the error then
// comes as an <Error> document in the body. nullopt for a
// <CompleteMultipartUploadResult>, the error's code and message for an
// <Error>.
StatusOr<std::optional<S3ErrorBody>> ParseCompleteMultipartUpload(
    std::string_view xml);

// "2026-12-24T12:36:13.000Z" (ISO 8601 in UTC, as S3 listings write it;
// fractional seconds optional). kInternal when malformed.
StatusOr<Time> ParseIso8601Utc(std::string_view text);

// Escapes &, <, >, " and ' for element text.
std::string XmlEscape(std::string_view text);

}  // namespace rfs::storage::internal

#endif  // RFS_STORAGE_INTERNAL_S3_XML_H_
