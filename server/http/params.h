#ifndef RFS_SERVER_HTTP_PARAMS_H_
#define RFS_SERVER_HTTP_PARAMS_H_

#include <cstdint>
#include <optional>
#include <string>

#include "core/text.h"
#include "server/http/http_server.h"

namespace rfs::server::http {

// An integer query parameter in [min, max], `fallback` when absent. On a
// malformed or out-of-range value writes a 400 invalid_argument naming the
// parameter and returns nullopt.
std::optional<int64_t> QueryInt(Exchange& ex,
                                const std::string& name,
                                int64_t fallback,
                                int64_t min,
                                int64_t max);

struct Paging {
  int limit = 50;
  int offset = 0;
};
// limit (1..1000, default 50) and offset (>= 0, default 0).
std::optional<Paging> QueryPaging(Exchange& ex);

// A query parameter naming one value of an enumeration, read by `parse`
// (text -> StatusOr<E>) into `out` when present. False after writing a 400
// invalid_argument with parse's message, naming the parameter.
template <typename E, typename Parse>
bool QueryEnum(Exchange& ex,
               const std::string& name,
               Parse parse,
               std::optional<E>& out) {
  const auto text = ex.Query(name);
  if (!text) return true;
  auto parsed = parse(*text);
  if (!parsed.ok()) {
    ex.Error(400,
             code::kInvalidArgument,
             std::string(parsed.status().message()),
             {{"parameter", name}});
    return false;
  }
  out = *parsed;
  return true;
}

}  // namespace rfs::server::http

#endif  // RFS_SERVER_HTTP_PARAMS_H_
