#include "server/auth/auth.h"

#include "core/encoding.h"
#include "core/time.h"
#include "storage/sha256.h"

namespace rfs::server::auth {

std::vector<std::string> ScopeSet::Names() const {
  if (bits_ == 0) return {"any"};
  std::vector<std::string> out;
  for (TokenScope s :
       {TokenScope::kUpload, TokenScope::kAnalyst, TokenScope::kLocate}) {
    if ((bits_ & Bit(s)) != 0) out.emplace_back(storage::TokenScopeName(s));
  }
  out.emplace_back("admin");
  return out;
}

StatusOr<std::string> GenerateToken() {
  RFS_ASSIGN_OR_RETURN(std::string bytes, RandomBytes(32));
  return "rfs_" + Base64UrlEncode(bytes);
}

std::string HashToken(std::string_view token) {
  return storage::Sha256Hex(token);
}

StatusOr<std::optional<Principal>> Authenticate(storage::Database& db,
                                                std::string_view token) {
  if (token.empty() || token.size() > 256) return std::optional<Principal>();
  storage::TokenStore store(db);
  RFS_ASSIGN_OR_RETURN(std::optional<storage::TokenRecord> record,
                       store.FindActiveByHash(HashToken(token)));
  if (!record) return std::optional<Principal>();
  return std::optional<Principal>(
      Principal{record->key, record->name, record->scope});
}

StatusOr<CreatedToken> CreateToken(storage::Database& db,
                                   std::string_view name,
                                   TokenScope scope) {
  RFS_ASSIGN_OR_RETURN(std::string secret, GenerateToken());
  storage::TokenStore store(db);
  RFS_ASSIGN_OR_RETURN(const int64_t key,
                       store.Insert(name, scope, HashToken(secret), Now()));
  return CreatedToken{key, std::move(secret)};
}

}  // namespace rfs::server::auth
