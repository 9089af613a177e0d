#ifndef RFS_STORAGE_TOKEN_STORE_H_
#define RFS_STORAGE_TOKEN_STORE_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "core/time.h"
#include "storage/database.h"

namespace rfs::storage {

// What a bearer token may do (docs/api.md, "Auth"). `kAdmin` implies every
// other scope; the server decides what each scope allows.
enum class TokenScope { kUpload, kAnalyst, kLocate, kAdmin };

// "upload", "analyst", "locate", "admin".
std::string_view TokenScopeName(TokenScope scope);
// The inverse of TokenScopeName; kInvalidArgument names the accepted values.
StatusOr<TokenScope> ParseTokenScope(std::string_view name);

// One row of `tokens`. The secret itself is never stored: only its SHA-256.
struct TokenRecord {
  int64_t key = 0;
  std::string name;
  TokenScope scope = TokenScope::kUpload;
  std::string token_sha256;  // 64 lower-case hex digits.
  Time created_at;
  std::optional<Time> revoked_at;
  friend bool operator==(const TokenRecord&, const TokenRecord&) = default;
};

// API tokens in a Database. Holds a reference to `db`, which must outlive
// the store; not thread-safe, like the Database.
class TokenStore {
 public:
  explicit TokenStore(Database& db) : db_(db) {}

  // Stores a new token and returns its key. kInvalidArgument for a name
  // outside 1..64 characters of [A-Za-z0-9._-] or a malformed hash;
  // kAlreadyExists when a token that is not revoked has this name, or the
  // hash is taken.
  StatusOr<int64_t> Insert(std::string_view name,
                           TokenScope scope,
                           std::string_view token_sha256,
                           Time now);

  // The token with this hash when it exists and is not revoked; nullopt
  // otherwise (unknown and revoked look the same to callers).
  StatusOr<std::optional<TokenRecord>> FindActiveByHash(
      std::string_view token_sha256);

  // Every token, oldest first; revoked ones only with `include_revoked`.
  StatusOr<std::vector<TokenRecord>> List(bool include_revoked);

  // Revokes the active token named `name`. kNotFound when there is none.
  Status Revoke(std::string_view name, Time now);

 private:
  Database& db_;
};

}  // namespace rfs::storage

#endif  // RFS_STORAGE_TOKEN_STORE_H_
