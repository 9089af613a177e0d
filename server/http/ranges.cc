#include "server/http/ranges.h"

#include <algorithm>
#include <cctype>

#include "core/text.h"

namespace rfs::server::http {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) {
    s.remove_prefix(1);
  }
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t'))
    s.remove_suffix(1);
  return s;
}

std::optional<uint64_t> Digits(std::string_view s) {
  const std::optional<int64_t> n = ParseNonNegative(s);
  return n ? std::optional<uint64_t>(static_cast<uint64_t>(*n)) : std::nullopt;
}

// One range-spec against `size`: the bytes it covers, nullopt when it is not
// satisfiable, or false in `ok` when it is malformed.
std::optional<ByteRange> Resolve(std::string_view spec,
                                 uint64_t size,
                                 bool& ok) {
  ok = false;
  const size_t dash = spec.find('-');
  if (dash == std::string_view::npos) return std::nullopt;
  const std::string_view a = spec.substr(0, dash);
  const std::string_view b = spec.substr(dash + 1);
  if (a.empty()) {  // -suffix: the last `suffix` bytes.
    const std::optional<uint64_t> suffix = Digits(b);
    if (!suffix) return std::nullopt;
    ok = true;
    if (*suffix == 0 || size == 0) return std::nullopt;
    return ByteRange{size - std::min(*suffix, size), size - 1};
  }
  const std::optional<uint64_t> first = Digits(a);
  if (!first) return std::nullopt;
  std::optional<uint64_t> last;
  if (!b.empty()) {
    last = Digits(b);
    if (!last || *last < *first) return std::nullopt;
  }
  ok = true;
  if (*first >= size) return std::nullopt;
  return ByteRange{*first, std::min(last.value_or(size - 1), size - 1)};
}

std::string ContentRange(const ByteRange& r, uint64_t size) {
  return "bytes " + std::to_string(r.first) + "-" + std::to_string(r.last) +
         "/" + std::to_string(size);
}

std::string PartHeader(const std::string& boundary,
                       const std::string& content_type,
                       const ByteRange& r,
                       uint64_t size) {
  std::string h = "\r\n--" + boundary + "\r\n";
  if (!content_type.empty()) h += "Content-Type: " + content_type + "\r\n";
  h += "Content-Range: " + ContentRange(r, size) + "\r\n\r\n";
  return h;
}

// The boundary: fixed, and checked not to occur in the body it separates.
std::string Boundary(const std::string& body) {
  std::string b = "rfs-byteranges-3d6f0a";
  while (body.find(b) != std::string::npos) b += 'x';
  return b;
}

}  // namespace

RangePlan PlanRanges(std::string_view header, uint64_t size, size_t max_parts) {
  RangePlan plan;
  header = Trim(header);
  if (header.size() < 6 || header.substr(0, 6) != "bytes=") return plan;
  std::string_view rest = header.substr(6);
  std::vector<ByteRange> wanted;
  size_t count = 0;
  while (true) {
    const size_t comma = rest.find(',');
    const std::string_view spec = Trim(rest.substr(0, comma));
    if (!spec.empty()) {
      ++count;
      bool ok = false;
      std::optional<ByteRange> r = Resolve(spec, size, ok);
      if (!ok) return plan;
      if (r) wanted.push_back(*r);
    }
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
  if (count == 0) return plan;
  if (wanted.empty()) {
    plan.outcome = RangePlan::Outcome::kUnsatisfiable;
    return plan;
  }
  std::sort(wanted.begin(), wanted.end(), [](const auto& x, const auto& y) {
    return x.first < y.first;
  });
  for (const ByteRange& r : wanted) {
    if (!plan.parts.empty() && r.first <= plan.parts.back().last + 1) {
      plan.parts.back().last = std::max(plan.parts.back().last, r.last);
    } else {
      plan.parts.push_back(r);
    }
  }
  if (plan.parts.size() > max_parts) {
    plan.parts.clear();
    return plan;
  }
  plan.outcome = RangePlan::Outcome::kPartial;
  return plan;
}

bool ApplyRanges(const std::optional<std::string>& range,
                 const std::optional<std::string>& if_range,
                 httplib::Response& res) {
  if (!range || res.status != 200 || res.content_provider_) return false;
  // If-Range compares strongly (RFC 9110 section 13.1.5): a weak or absent
  // validator, or a date, never matches, and the whole resource is sent.
  if (if_range &&
      (if_range->starts_with("W/") || !if_range->starts_with("\"") ||
       *if_range != res.get_header_value("ETag"))) {
    return false;
  }
  const uint64_t size = res.body.size();
  const RangePlan plan = PlanRanges(*range, size);
  switch (plan.outcome) {
    case RangePlan::Outcome::kFull:
      return false;
    case RangePlan::Outcome::kUnsatisfiable:
      res.status = 416;
      res.headers.erase("Content-Range");
      res.set_header("Content-Range", "bytes */" + std::to_string(size));
      res.body.clear();
      return true;
    case RangePlan::Outcome::kPartial:
      break;
  }
  if (plan.parts.size() == 1) {
    const ByteRange& r = plan.parts.front();
    res.status = 206;
    res.headers.erase("Content-Range");
    res.set_header("Content-Range", ContentRange(r, size));
    res.body = res.body.substr(r.first, r.size());
    return false;
  }
  const std::string content_type = res.get_header_value("Content-Type");
  const std::string boundary = Boundary(res.body);
  std::string out;
  for (const ByteRange& r : plan.parts) {
    out += PartHeader(boundary, content_type, r, size);
    out.append(res.body, r.first, r.size());
  }
  out += "\r\n--" + boundary + "--\r\n";
  // A multipart answer is never larger than the representation: when the
  // part headers would make it so, the whole representation goes instead.
  if (out.size() >= size) return false;
  res.status = 206;
  res.body = std::move(out);
  res.headers.erase("Content-Type");
  res.set_header("Content-Type", "multipart/byteranges; boundary=" + boundary);
  return false;
}

}  // namespace rfs::server::http
