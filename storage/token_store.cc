#include "storage/token_store.h"

#include <string>

#include "storage/sha256.h"

namespace rfs::storage {
namespace {

constexpr std::string_view kColumns =
    "key, name, scope, token_sha256, created_at_ns, revoked_at_ns";

StatusOr<TokenRecord> ReadToken(const Statement& s) {
  TokenRecord r;
  r.key = s.ColumnInt64(0);
  r.name = std::string(s.ColumnText(1));
  RFS_ASSIGN_OR_RETURN(r.scope, ParseTokenScope(s.ColumnText(2)));
  r.token_sha256 = std::string(s.ColumnText(3));
  r.created_at = Time::FromNs(s.ColumnInt64(4));
  if (!s.ColumnIsNull(5)) r.revoked_at = Time::FromNs(s.ColumnInt64(5));
  return r;
}

Status ValidateName(std::string_view name) {
  if (name.empty() || name.size() > 64) {
    return InvalidArgumentError("must be 1 to 64 characters", "token name");
  }
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                    (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-';
    if (!ok) {
      return InvalidArgumentError(
          std::string("character '") + c + "' is not one of [A-Za-z0-9._-]",
          "token name");
    }
  }
  return Status::Ok();
}

}  // namespace

std::string_view TokenScopeName(TokenScope scope) {
  switch (scope) {
    case TokenScope::kUpload:
      return "upload";
    case TokenScope::kAnalyst:
      return "analyst";
    case TokenScope::kLocate:
      return "locate";
    case TokenScope::kAdmin:
      return "admin";
  }
  return "upload";
}

StatusOr<TokenScope> ParseTokenScope(std::string_view name) {
  for (TokenScope s : {TokenScope::kUpload,
                       TokenScope::kAnalyst,
                       TokenScope::kLocate,
                       TokenScope::kAdmin}) {
    if (TokenScopeName(s) == name) return s;
  }
  return InvalidArgumentError("'" + std::string(name) +
                                  "' is not one of upload, analyst, locate, "
                                  "admin",
                              "scope");
}

StatusOr<int64_t> TokenStore::Insert(std::string_view name,
                                     TokenScope scope,
                                     std::string_view token_sha256,
                                     Time now) {
  RFS_RETURN_IF_ERROR(ValidateName(name));
  if (!IsSha256Hex(token_sha256)) {
    return InvalidArgumentError("not 64 lower-case hex digits", "token_sha256");
  }
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("INSERT INTO tokens (name, scope, token_sha256, "
                  "created_at_ns) VALUES (?, ?, ?, ?) RETURNING key"));
  RFS_RETURN_IF_ERROR(
      stmt.BindAll(name, TokenScopeName(scope), token_sha256, now.ns()));
  auto key = stmt.RunReturningInt64();
  if (!key.ok() && key.status().code() == StatusCode::kAlreadyExists) {
    return AlreadyExistsError("a token named '" + std::string(name) +
                              "' exists and is not revoked");
  }
  return key;
}

StatusOr<std::optional<TokenRecord>> TokenStore::FindActiveByHash(
    std::string_view token_sha256) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("SELECT " + std::string(kColumns) +
                  " FROM tokens WHERE token_sha256 = ? AND revoked_at_ns IS "
                  "NULL"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, token_sha256));
  RFS_ASSIGN_OR_RETURN(const bool found, stmt.Step());
  if (!found) return std::optional<TokenRecord>();
  RFS_ASSIGN_OR_RETURN(TokenRecord r, ReadToken(stmt));
  return std::optional<TokenRecord>(std::move(r));
}

StatusOr<std::vector<TokenRecord>> TokenStore::List(bool include_revoked) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("SELECT " + std::string(kColumns) + " FROM tokens" +
                  (include_revoked ? "" : " WHERE revoked_at_ns IS NULL") +
                  " ORDER BY key"));
  std::vector<TokenRecord> out;
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    RFS_ASSIGN_OR_RETURN(TokenRecord r, ReadToken(stmt));
    out.push_back(std::move(r));
  }
  return out;
}

Status TokenStore::Revoke(std::string_view name, Time now) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("UPDATE tokens SET revoked_at_ns = ? WHERE name = ? AND "
                  "revoked_at_ns IS NULL"));
  RFS_RETURN_IF_ERROR(stmt.BindAll(now.ns(), name));
  RFS_RETURN_IF_ERROR(stmt.Run());
  if (db_.Changes() == 0) {
    return NotFoundError("no active token named '" + std::string(name) + "'");
  }
  return Status::Ok();
}

}  // namespace rfs::storage
