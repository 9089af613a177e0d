#include "server/http/params.h"

namespace rfs::server::http {

std::optional<int64_t> QueryInt(Exchange& ex,
                                const std::string& name,
                                int64_t fallback,
                                int64_t min,
                                int64_t max) {
  const std::optional<std::string> text = ex.Query(name);
  if (!text) return fallback;
  std::optional<int64_t> v;
  if (!text->empty() && (*text)[0] == '-') {
    if (auto abs = ParseNonNegative(text->substr(1))) v = -*abs;
  } else {
    v = ParseNonNegative(*text);
  }
  if (!v || *v < min || *v > max) {
    ex.Error(400,
             code::kInvalidArgument,
             "query parameter '" + name + "' must be an integer from " +
                 std::to_string(min) + " to " + std::to_string(max),
             {{"parameter", name}, {"value", *text}});
    return std::nullopt;
  }
  return v;
}

std::optional<Paging> QueryPaging(Exchange& ex) {
  const auto limit = QueryInt(ex, "limit", 50, 1, 1000);
  if (!limit) return std::nullopt;
  const auto offset = QueryInt(ex, "offset", 0, 0, 1'000'000'000);
  if (!offset) return std::nullopt;
  return Paging{static_cast<int>(*limit), static_cast<int>(*offset)};
}

}  // namespace rfs::server::http
