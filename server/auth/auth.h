#ifndef RFS_SERVER_AUTH_AUTH_H_
#define RFS_SERVER_AUTH_AUTH_H_

#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "storage/database.h"
#include "storage/token_store.h"

namespace rfs::server::auth {

using storage::TokenScope;

// Who made a request: the token it carried.
struct Principal {
  int64_t token_key = 0;
  std::string name;
  TokenScope scope = TokenScope::kUpload;
  bool is_admin() const { return scope == TokenScope::kAdmin; }
};

// The scopes a route admits. kAdmin is always admitted (it implies every
// scope); an empty set admits any valid token.
class ScopeSet {
 public:
  ScopeSet() = default;
  ScopeSet(std::initializer_list<TokenScope> scopes) {
    for (TokenScope s : scopes) bits_ |= Bit(s);
  }
  static ScopeSet Any() { return ScopeSet(); }
  bool Admits(TokenScope s) const {
    return bits_ == 0 || s == TokenScope::kAdmin || (bits_ & Bit(s)) != 0;
  }
  bool any() const { return bits_ == 0; }
  // The admitted scope names, admin last ("any" for the empty set).
  std::vector<std::string> Names() const;

 private:
  static unsigned Bit(TokenScope s) { return 1u << static_cast<int>(s); }
  unsigned bits_ = 0;
};

// A new secret: "rfs_" + 43 characters of base64url (32 random bytes from
// OpenSSL's CSPRNG). kInternal when the generator fails.
StatusOr<std::string> GenerateToken();

// SHA-256 (hex) of a token: all the database ever holds of it.
std::string HashToken(std::string_view token);

// The principal of a bearer token, or nullopt when no active token matches.
// Looks the token up by its hash, so no secret comparison happens here.
StatusOr<std::optional<Principal>> Authenticate(storage::Database& db,
                                                std::string_view token);

// Creates a token and returns the secret, which is shown once and never
// stored. Errors of TokenStore::Insert.
struct CreatedToken {
  int64_t key = 0;
  std::string secret;
};
StatusOr<CreatedToken> CreateToken(storage::Database& db,
                                   std::string_view name,
                                   TokenScope scope);

}  // namespace rfs::server::auth

#endif  // RFS_SERVER_AUTH_AUTH_H_
