// The PostgreSQL backend of storage::Database over libpq
// (storage/internal/database_impl.h). One connection, used synchronously;
// statements are prepared on the server once per distinct SQL text and
// connection, parameters go as text (BYTEA ones in binary), results come
// back in text format, whole (PQexecPrepared).
#include <libpq-fe.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <unordered_map>
#include <utility>
#include <vector>

#include "storage/internal/database_impl.h"
#include "storage/internal/postgres_error.h"
#include "storage/store_metrics.h"

namespace rfs::storage {
namespace {

constexpr Oid kByteaOid = 17;
constexpr Oid kBoolOid = 16;

// A statement prepared on the server: its name and what describing it said.
struct Prepared {
  std::string name;
  std::vector<Oid> parameter_types;
  int columns = 0;
};

// The connection, shared with its statements so that one may outlive the
// Database (as on SQLite); closed by the last owner.
struct Connection {
  PGconn* conn = nullptr;
  int64_t changes = 0;
  int64_t statements_made = 0;
  std::unordered_map<std::string, Prepared> prepared;
  ~Connection() {
    if (conn != nullptr) PQfinish(conn);
  }
  bool lost() const { return PQstatus(conn) != CONNECTION_OK; }
};

using ResultPtr = std::unique_ptr<PGresult, void (*)(PGresult*)>;

ResultPtr Own(PGresult* r) { return ResultPtr(r, PQclear); }

std::string_view Field(const PGresult* r, int field) {
  const char* v = r != nullptr ? PQresultErrorField(r, field) : nullptr;
  return v != nullptr ? std::string_view(v) : std::string_view();
}

// The Status of a result: ok for `expected` (or tuples), else its error.
Status ResultStatus(const Connection& c,
                    const PGresult* r,
                    std::string_view sql) {
  const ExecStatusType st =
      r != nullptr ? PQresultStatus(r) : PGRES_FATAL_ERROR;
  if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK) return Status::Ok();
  const std::string_view message =
      r != nullptr ? Field(r, PG_DIAG_MESSAGE_PRIMARY) : std::string_view();
  return internal::PostgresStatus(
      Field(r, PG_DIAG_SQLSTATE),
      message.empty() ? std::string_view(PQerrorMessage(c.conn)) : message,
      Field(r, PG_DIAG_MESSAGE_DETAIL),
      sql,
      c.lost());
}

// Rows changed, as SQLite's changes(): only INSERT, UPDATE, DELETE count.
void RecordChanges(Connection& c, const PGresult* r) {
  const std::string_view command = PQcmdStatus(const_cast<PGresult*>(r));
  if (command.starts_with("INSERT") || command.starts_with("UPDATE") ||
      command.starts_with("DELETE") || command.starts_with("MERGE")) {
    c.changes = std::atoll(PQcmdTuples(const_cast<PGresult*>(r)));
  }
}

// BYTEA's text output, "\x" and two hex digits per byte.
std::string DecodeBytea(std::string_view hex) {
  if (!hex.starts_with("\\x")) return std::string(hex);
  auto nibble = [](char c) {
    return c <= '9' ? c - '0' : (c | 0x20) - 'a' + 10;
  };
  std::string out((hex.size() - 2) / 2, '\0');
  for (size_t i = 0; i < out.size(); ++i) {
    out[i] =
        static_cast<char>(nibble(hex[2 + 2 * i]) << 4 | nibble(hex[3 + 2 * i]));
  }
  return out;
}

std::string DoubleText(double v) {
  if (std::isinf(v)) return v > 0 ? "Infinity" : "-Infinity";
  // SQLite stores an integral REAL as an integer and so reads -0.0 back as
  // 0.0; PostgreSQL keeps the sign. Both backends must give runs the same
  // inputs, bit for bit.
  if (v == 0) return "0";
  char buf[32];
  const int n = std::snprintf(buf, sizeof(buf), "%.17g", v);
  return std::string(buf, static_cast<size_t>(n));
}

class PostgresStatement final : public internal::StatementImpl {
 public:
  PostgresStatement(std::shared_ptr<Connection> c,
                    const Prepared& prepared,
                    std::string sql)
      : StatementImpl(std::move(sql)),
        c_(std::move(c)),
        prepared_(prepared),
        values_(prepared.parameter_types.size()),
        borrowed_(prepared.parameter_types.size()),
        result_(nullptr, PQclear) {}

  Status BindInt64(int index, int64_t value) override {
    return Set(index, std::to_string(value));
  }
  Status BindDouble(int index, double value) override {
    return Set(index, DoubleText(value));
  }
  Status BindText(int index, std::string_view text) override {
    if (text.find('\0') != std::string_view::npos) {
      return InvalidArgumentError(
          "parameter " + std::to_string(index) +
          " is text with a NUL byte, which PostgreSQL text cannot hold, in: " +
          internal::TruncatedSql(sql()));
    }
    return Set(index, std::string(text));
  }
  Status BindBlob(int index, std::string_view bytes, bool copy) override {
    if (copy) return Set(index, std::string(bytes), /*binary=*/true);
    RFS_RETURN_IF_ERROR(Set(index, std::nullopt));
    borrowed_[index - 1] = bytes;
    return Status::Ok();
  }
  Status BindNull(int index) override { return Set(index, std::nullopt); }
  StatusOr<bool> Step() override;
  void Reset() override { result_.reset(); }
  void ClearBindings() override {
    for (auto& v : values_) v.reset();
    for (auto& b : borrowed_) b.reset();
  }

  int ColumnCount() const override { return prepared_.columns; }
  int64_t ColumnInt64(int column) const override;
  double ColumnDouble(int column) const override;
  std::string_view ColumnText(int column) const override;
  std::string_view ColumnBlob(int column) const override {
    return ColumnText(column);
  }
  bool ColumnIsNull(int column) const override {
    return PQgetisnull(result_.get(), row_, column) != 0;
  }

 private:
  struct Value {
    std::string bytes;
    bool binary = false;
  };

  Status Set(int index, std::optional<std::string> v, bool binary = false);
  std::string_view Raw(int column) const {
    if (PQgetisnull(result_.get(), row_, column)) return {};
    return std::string_view(PQgetvalue(result_.get(), row_, column),
                            PQgetlength(result_.get(), row_, column));
  }

  std::shared_ptr<Connection> c_;
  Prepared prepared_;
  std::vector<std::optional<Value>> values_;
  // BindBlobNoCopy's bytes, sent without a copy.
  std::vector<std::optional<std::string_view>> borrowed_;
  ResultPtr result_;
  int row_ = -1;
  // BYTEA columns of the current row, decoded when first read.
  mutable std::vector<std::optional<std::string>> decoded_;
};

Status PostgresStatement::Set(int index,
                              std::optional<std::string> v,
                              bool binary) {
  if (index < 1 || index > static_cast<int>(values_.size())) {
    return InternalError("parameter index " + std::to_string(index) +
                         " out of range (the statement has " +
                         std::to_string(values_.size()) +
                         "), in: " + internal::TruncatedSql(sql()));
  }
  borrowed_[index - 1].reset();
  if (!v) {
    values_[index - 1].reset();
    return Status::Ok();
  }
  // BYTEA parameters take their bytes in binary, whatever was bound: the
  // text form of BYTEA would read backslashes as escapes.
  binary = binary || prepared_.parameter_types[index - 1] == kByteaOid;
  values_[index - 1] = Value{std::move(*v), binary};
  return Status::Ok();
}

StatusOr<bool> PostgresStatement::Step() {
  if (result_ == nullptr) {
    const size_t n = values_.size();
    std::vector<const char*> data(n, nullptr);
    std::vector<int> lengths(n, 0), formats(n, 0);
    static constexpr char kEmpty = 0;
    for (size_t i = 0; i < n; ++i) {
      if (borrowed_[i]) {
        data[i] =
            borrowed_[i]->data() != nullptr ? borrowed_[i]->data() : &kEmpty;
        lengths[i] = static_cast<int>(borrowed_[i]->size());
        formats[i] = 1;
      } else if (values_[i]) {
        data[i] = values_[i]->bytes.c_str();
        lengths[i] = static_cast<int>(values_[i]->bytes.size());
        formats[i] = values_[i]->binary ? 1 : 0;
      }
    }
    const auto sent = std::chrono::steady_clock::now();
    result_ = Own(PQexecPrepared(c_->conn,
                                 prepared_.name.c_str(),
                                 static_cast<int>(n),
                                 data.data(),
                                 lengths.data(),
                                 formats.data(),
                                 /*resultFormat=*/0));
    StoreMetrics::Global().ObserveQuery(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - sent)
            .count());
    if (Status s = ResultStatus(*c_, result_.get(), sql()); !s.ok()) {
      result_.reset();
      return s;
    }
    RecordChanges(*c_, result_.get());
    row_ = -1;
  }
  if (row_ + 1 >= PQntuples(result_.get())) {
    row_ = PQntuples(result_.get());
    return false;
  }
  ++row_;
  decoded_.assign(PQnfields(result_.get()), std::nullopt);
  return true;
}

int64_t PostgresStatement::ColumnInt64(int column) const {
  const std::string_view v = Raw(column);
  if (v.empty()) return 0;
  if (PQftype(result_.get(), column) == kBoolOid) return v == "t" ? 1 : 0;
  int64_t out = 0;
  const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), out);
  if (ec == std::errc() && end == v.data() + v.size()) return out;
  // A REAL read as an integer truncates, as in SQLite.
  return static_cast<int64_t>(ColumnDouble(column));
}

double PostgresStatement::ColumnDouble(int column) const {
  const std::string_view v = Raw(column);
  if (v.empty()) return 0.0;
  double out = 0.0;
  // from_chars reads "inf", "-infinity" and "nan" in any case, never the
  // locale's decimal point.
  std::from_chars(v.data(), v.data() + v.size(), out);
  return out;
}

std::string_view PostgresStatement::ColumnText(int column) const {
  if (PQftype(result_.get(), column) != kByteaOid) return Raw(column);
  if (column < 0 || static_cast<size_t>(column) >= decoded_.size()) return {};
  auto& d = decoded_[column];
  if (!d) d = DecodeBytea(Raw(column));
  return *d;
}

class PostgresDatabase final : public internal::DatabaseImpl {
 public:
  PostgresDatabase(std::string url, std::shared_ptr<Connection> c)
      : DatabaseImpl({}, std::move(url)), c_(std::move(c)) {}

  SqlBackend backend() const override { return SqlBackend::kPostgres; }
  Status Exec(std::string_view sql) override;
  StatusOr<std::unique_ptr<internal::StatementImpl>> Prepare(
      std::string_view sql) override;
  Status Begin(Transaction::Mode) override {
    // Every mode alike: see Transaction::Mode in storage/database.h.
    return Exec("BEGIN ISOLATION LEVEL SERIALIZABLE");
  }
  StatusOr<std::string> ReadBlob(std::string_view,
                                 std::string_view,
                                 int64_t) override {
    return UnimplementedError(
        "ReadBlob reads by SQLite rowid; PostgreSQL has none: SELECT the "
        "column instead");
  }
  Status BackupTo(const std::filesystem::path& dest) override {
    return UnimplementedError(
        "BackupTo uses SQLite's backup API; back a PostgreSQL database up "
        "with pg_dump",
        dest.string());
  }
  int64_t Changes() const override { return c_->changes; }
  bool InTransaction() const override {
    const PGTransactionStatusType t = PQtransactionStatus(c_->conn);
    return t == PQTRANS_INTRANS || t == PQTRANS_INERROR;
  }

 private:
  StatusOr<Prepared> PrepareOnServer(const std::string& sql, int parameters);

  std::shared_ptr<Connection> c_;
};

Status PostgresDatabase::Exec(std::string_view sql) {
  const std::string text(sql);
  const bool commit = text == "COMMIT";
  ResultPtr r = Own(PQexec(c_->conn, text.c_str()));
  RFS_RETURN_IF_ERROR(ResultStatus(*c_, r.get(), text));
  RecordChanges(*c_, r.get());
  // COMMIT of a transaction that an error aborted "succeeds" as ROLLBACK.
  if (commit && std::string_view(PQcmdStatus(r.get())) == "ROLLBACK") {
    return FailedPreconditionError(
        "the transaction was aborted by an earlier error and has been rolled "
        "back; nothing was committed");
  }
  return Status::Ok();
}

StatusOr<Prepared> PostgresDatabase::PrepareOnServer(const std::string& sql,
                                                     int parameters) {
  Prepared p;
  p.name = "rfs_" + std::to_string(++c_->statements_made);
  ResultPtr made =
      Own(PQprepare(c_->conn, p.name.c_str(), sql.c_str(), 0, nullptr));
  RFS_RETURN_IF_ERROR(ResultStatus(*c_, made.get(), sql));
  ResultPtr described = Own(PQdescribePrepared(c_->conn, p.name.c_str()));
  RFS_RETURN_IF_ERROR(ResultStatus(*c_, described.get(), sql));
  const int n = PQnparams(described.get());
  if (n != parameters) {
    return InternalError("the server counts " + std::to_string(n) +
                         " parameters where the SQL numbers " +
                         std::to_string(parameters) +
                         " (every ?N up to the highest must be used), in: " +
                         internal::TruncatedSql(sql));
  }
  for (int i = 0; i < n; ++i)
    p.parameter_types.push_back(PQparamtype(described.get(), i));
  p.columns = PQnfields(described.get());
  return p;
}

StatusOr<std::unique_ptr<internal::StatementImpl>> PostgresDatabase::Prepare(
    std::string_view sql) {
  int parameters = 0;
  RFS_ASSIGN_OR_RETURN(std::string text,
                       internal::ToPostgresParameters(sql, &parameters));
  auto it = c_->prepared.find(text);
  if (it == c_->prepared.end()) {
    RFS_ASSIGN_OR_RETURN(Prepared p, PrepareOnServer(text, parameters));
    it = c_->prepared.emplace(text, std::move(p)).first;
  }
  return std::unique_ptr<internal::StatementImpl>(
      std::make_unique<PostgresStatement>(c_, it->second, std::string(sql)));
}

void IgnoreNotice(void*, const char*) {}

// The session settings that OpenOptions and the stores rely on.
Status ApplySettings(PostgresDatabase& db, const OpenOptions& options) {
  const bool durable = options.synchronous == OpenOptions::Synchronous::kFull;
  return db.Exec(
      std::string("SET client_encoding = 'UTF8'; SET extra_float_digits = 1;"
                  " SET synchronous_commit = ") +
      (durable ? "on" : "off") +
      // lock_timeout 0 would wait for ever, where SQLite's 0 does not wait.
      "; SET lock_timeout = " +
      std::to_string(std::max(1, options.busy_timeout_ms)));
}

}  // namespace

namespace internal {

StatusOr<std::unique_ptr<DatabaseImpl>> OpenPostgres(
    std::string_view url, const OpenOptions& options) {
  auto c = std::make_shared<Connection>();
  const std::string text(url);
  c->conn = PQconnectdb(text.c_str());
  if (c->conn == nullptr)
    return ResourceExhaustedError("libpq could not allocate a connection");
  if (PQstatus(c->conn) != CONNECTION_OK) {
    return PostgresStatus("", PQerrorMessage(c->conn), "", "", true)
        .WithContext("connecting to PostgreSQL");
  }
  // NOTICEs (CREATE ... IF NOT EXISTS skipping) would go to stderr.
  PQsetNoticeProcessor(c->conn, IgnoreNotice, nullptr);
  auto db = std::make_unique<PostgresDatabase>(text, std::move(c));
  RFS_RETURN_IF_ERROR(ApplySettings(*db, options));
  return std::unique_ptr<DatabaseImpl>(std::move(db));
}

}  // namespace internal
}  // namespace rfs::storage
