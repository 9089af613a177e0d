#ifndef RFS_STORAGE_INTERNAL_POSTGRES_ERROR_H_
#define RFS_STORAGE_INTERNAL_POSTGRES_ERROR_H_

#include <string>
#include <string_view>

#include "core/status.h"

namespace rfs::storage::internal {

// The Status code for a PostgreSQL SQLSTATE (five characters), the mapping of
// storage/database.h and docs/storage.md:
//   23505 unique_violation                    -> kAlreadyExists
//   23503 foreign_key_violation, other 23xxx  -> kFailedPrecondition
//   23502 not_null, 23514 check, class 22     -> kInvalidArgument
//   40001 serialization_failure, 40P01 deadlock_detected, 55P03
//         lock_not_available (lock_timeout), other 40xxx, class 25 (a
//         transaction an error aborted), class 55 -> kFailedPrecondition
//   class 08 (connection), 57P01..57P05 (the server ended the session),
//         class 58 (system, I/O)              -> kIoError
//   class 53 (insufficient resources), class 54 (program limits)
//                                             -> kResourceExhausted
//   57014 query_canceled                      -> kCancelled
//   XX001 data_corrupted, XX002 index_corrupted -> kDataLoss
//   class 42 (syntax, undefined table...), 0A000 and anything else
//                                             -> kInternal (a bug here)
// An empty SQLSTATE (libpq's own errors) is kInternal.
StatusCode StatusCodeForSqlState(std::string_view sqlstate);

// True for the transient conflicts whose messages start with "database is
// busy", as SQLite's SQLITE_BUSY: a retry may succeed.
bool IsBusySqlState(std::string_view sqlstate);

// The Status of a failed PostgreSQL call: "<server message> (<detail>)
// [SQLSTATE 23505] in: <SQL, truncated>". `connection_lost` forces kIoError
// whatever the SQLSTATE (libpq reports a dropped connection without one).
Status PostgresStatus(std::string_view sqlstate,
                      std::string_view message,
                      std::string_view detail,
                      std::string_view sql,
                      bool connection_lost = false);

// `sql` with SQLite's `?` and `?NNN` parameters rewritten to PostgreSQL's
// `$1`, `$2`... (outside quoted literals, identifiers and comments), and a
// trailing ';' dropped. `*parameters` is set to the highest number used.
// kInternal for an empty statement or a second statement after a ';'.
StatusOr<std::string> ToPostgresParameters(std::string_view sql,
                                           int* parameters);

}  // namespace rfs::storage::internal

#endif  // RFS_STORAGE_INTERNAL_POSTGRES_ERROR_H_
