#include "storage/internal/s3_xml.h"

#include <expat.h>

#include <cstdio>
#include <ctime>
#include <functional>
#include <limits>
#include <utility>

namespace rfs::storage::internal {
namespace {

// Called at the end of every element with the path of element names from the
// root down to it and the text it held (children's text excluded).
using ElementEnd = std::function<void(const std::vector<std::string>& path,
                                      const std::string& text)>;

struct ParseState {
  std::vector<std::string> path;
  std::string text;
  const ElementEnd* on_end = nullptr;
};

void OnStart(void* user, const XML_Char* name, const XML_Char** /*attrs*/) {
  auto* state = static_cast<ParseState*>(user);
  state->path.emplace_back(name);
  state->text.clear();
}

void OnText(void* user, const XML_Char* text, int length) {
  static_cast<ParseState*>(user)->text.append(text,
                                              static_cast<size_t>(length));
}

void OnEnd(void* user, const XML_Char* /*name*/) {
  auto* state = static_cast<ParseState*>(user);
  (*state->on_end)(state->path, state->text);
  state->path.pop_back();
  state->text.clear();
}

// Parses `xml` and returns the root element's name.
StatusOr<std::string> VisitXml(std::string_view xml, const ElementEnd& on_end) {
  if (xml.size() > static_cast<size_t>(std::numeric_limits<int>::max()))
    return InternalError("S3 answer too large to parse as XML");
  std::string root;
  const ElementEnd record_root = [&](const std::vector<std::string>& path,
                                     const std::string& text) {
    if (path.size() == 1) root = path[0];
    on_end(path, text);
  };
  ParseState state;
  state.on_end = &record_root;
  XML_Parser parser = XML_ParserCreate("UTF-8");
  if (parser == nullptr) return InternalError("expat: out of memory");
  XML_SetUserData(parser, &state);
  XML_SetElementHandler(parser, OnStart, OnEnd);
  XML_SetCharacterDataHandler(parser, OnText);
  const XML_Status parsed = XML_Parse(
      parser, xml.data(), static_cast<int>(xml.size()), /*isFinal=*/1);
  Status status;
  if (parsed != XML_STATUS_OK) {
    status =
        InternalError(std::string("malformed XML in the S3 answer: ") +
                      XML_ErrorString(XML_GetErrorCode(parser)) + " at line " +
                      std::to_string(XML_GetCurrentLineNumber(parser)));
  }
  XML_ParserFree(parser);
  if (!status.ok()) return status;
  return root;
}

Status WrongRoot(std::string_view expected, const std::string& got) {
  return InternalError("S3 answer is <" + got + ">, expected <" +
                       std::string(expected) + ">");
}

StatusOr<uint64_t> ParseSize(const std::string& text) {
  uint64_t value = 0;
  if (text.empty()) return InternalError("empty <Size> in an S3 listing");
  for (const char c : text) {
    if (c < '0' || c > '9' ||
        value > (std::numeric_limits<uint64_t>::max() - 9) / 10)
      return InternalError("bad <Size> '" + text + "' in an S3 listing");
    value = value * 10 + static_cast<uint64_t>(c - '0');
  }
  return value;
}

// Stores a parsed value in `field`, or returns why it could not be parsed.
template <typename T>
Status Assign(StatusOr<T> parsed, T& field) {
  if (!parsed.ok()) return parsed.status();
  field = *std::move(parsed);
  return Status::Ok();
}

}  // namespace

S3ErrorBody ParseS3ErrorBody(std::string_view xml) {
  S3ErrorBody error;
  const auto root = VisitXml(
      xml, [&](const std::vector<std::string>& path, const std::string& text) {
        if (path.size() != 2 || path[0] != "Error") return;
        if (path[1] == "Code") error.code = text;
        if (path[1] == "Message") error.message = text;
      });
  if (!root.ok() || *root != "Error") return {};
  return error;
}

StatusOr<S3ListPage> ParseListObjectsV2(std::string_view xml) {
  S3ListPage page;
  S3ListedObject current;
  Status field_error;
  const auto root = VisitXml(
      xml, [&](const std::vector<std::string>& path, const std::string& text) {
        if (path.size() == 2 && path[1] == "IsTruncated")
          page.is_truncated = text == "true";
        if (path.size() == 2 && path[1] == "NextContinuationToken")
          page.next_continuation_token = text;
        if (path.size() == 2 && path[1] == "Contents")
          page.objects.push_back(std::exchange(current, {}));
        if (path.size() != 3 || path[1] != "Contents" || !field_error.ok())
          return;
        if (path[2] == "Key") current.key = text;
        if (path[2] == "ETag") current.etag = text;
        if (path[2] == "Size")
          field_error = Assign(ParseSize(text), current.size_bytes);
        if (path[2] == "LastModified")
          field_error = Assign(ParseIso8601Utc(text), current.last_modified);
      });
  if (!root.ok()) return root.status();
  if (*root != "ListBucketResult") return WrongRoot("ListBucketResult", *root);
  RFS_RETURN_IF_ERROR(field_error);
  if (page.is_truncated && page.next_continuation_token.empty())
    return InternalError(
        "truncated S3 listing without a NextContinuationToken");
  return page;
}

StatusOr<std::string> ParseInitiateMultipartUpload(std::string_view xml) {
  std::string upload_id;
  const auto root = VisitXml(
      xml, [&](const std::vector<std::string>& path, const std::string& text) {
        if (path.size() == 2 && path[1] == "UploadId") upload_id = text;
      });
  if (!root.ok()) return root.status();
  if (*root != "InitiateMultipartUploadResult")
    return WrongRoot("InitiateMultipartUploadResult", *root);
  if (upload_id.empty())
    return InternalError("S3 multipart upload started without an UploadId");
  return upload_id;
}

StatusOr<std::optional<S3ErrorBody>> ParseCompleteMultipartUpload(
    std::string_view xml) {
  const auto root =
      VisitXml(xml, [](const std::vector<std::string>&, const std::string&) {});
  if (!root.ok()) return root.status();
  if (*root == "CompleteMultipartUploadResult")
    return std::optional<S3ErrorBody>();
  if (*root == "Error") return std::optional(ParseS3ErrorBody(xml));
  return WrongRoot("CompleteMultipartUploadResult", *root);
}

StatusOr<Time> ParseIso8601Utc(std::string_view text) {
  const std::string s(text);
  std::tm tm{};
  int consumed = 0;
  if (std::sscanf(s.c_str(),
                  "%4d-%2d-%2dT%2d:%2d:%2d%n",
                  &tm.tm_year,
                  &tm.tm_mon,
                  &tm.tm_mday,
                  &tm.tm_hour,
                  &tm.tm_min,
                  &tm.tm_sec,
                  &consumed) != 6)
    return InternalError("bad ISO 8601 time '" + s + "' in an S3 answer");
  int64_t fraction_ns = 0;
  size_t at = static_cast<size_t>(consumed);
  if (at < s.size() && s[at] == '.') {
    int64_t scale = 100'000'000;
    for (++at; at < s.size() && s[at] >= '0' && s[at] <= '9'; ++at) {
      fraction_ns += (s[at] - '0') * scale;
      scale /= 10;
    }
  }
  if (s.substr(at) != "Z")
    return InternalError("ISO 8601 time '" + s + "' is not in UTC (Z)");
  tm.tm_year -= 1900;
  tm.tm_mon -= 1;
  const int64_t seconds = timegm(&tm);
  return Time::FromNs(seconds * 1'000'000'000 + fraction_ns);
}

std::string XmlEscape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace rfs::storage::internal
