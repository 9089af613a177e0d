#include "tests/testing/server_fixture.h"

#include <gtest/gtest.h>

#include <thread>

#include "core/encoding.h"
#include "core/time.h"
#include "ingest/ingest.h"
#include "ingest/testing/synthetic_bundle.h"
#include "server/auth/auth.h"
#include "storage/data_dir.h"
#include "storage/sha256.h"

namespace rfs::testing {

Tokens CreateTokens(const std::filesystem::path& data_dir) {
  Tokens t;
  auto dir = storage::DataDir::Open(data_dir, /*create=*/true);
  EXPECT_TRUE(dir.ok()) << dir.status();
  if (!dir.ok()) return t;
  auto make = [&](const char* name, storage::TokenScope scope) {
    auto created = server::auth::CreateToken(dir->db(), name, scope);
    EXPECT_TRUE(created.ok()) << created.status();
    return created.ok() ? created->secret : std::string();
  };
  t.admin = make("admin", storage::TokenScope::kAdmin);
  t.upload = make("robot-1", storage::TokenScope::kUpload);
  t.upload2 = make("robot-2", storage::TokenScope::kUpload);
  t.analyst = make("alice", storage::TokenScope::kAnalyst);
  t.locate = make("phone", storage::TokenScope::kLocate);
  return t;
}

TestServer::TestServer(
    const std::function<void(server::ServerOptions&)>& tweak,
    const std::function<void(server::Server&)>& before_start) {
  data_dir_ = tmp_.path() / "data";
  tokens_ = CreateTokens(data_dir_);
  server::ServerOptions o;
  o.store.data = data_dir_;
  o.http.host = "127.0.0.1";
  o.http.port = 0;
  o.http.workers = 16;
  o.access_log = "";
  o.job_heartbeat_s = 0.2;
  o.job_poll_s = 0.05;
  o.job_retry_base_s = 0.1;
  if (tweak) tweak(o);
  auto created = server::Server::Create(o);
  if (!created.ok()) {
    ADD_FAILURE() << "server: " << created.status();
    return;
  }
  server_ = std::move(*created);
  if (before_start) before_start(*server_);
  const Status started = server_->Start();
  EXPECT_TRUE(started.ok()) << started;
}

TestServer::~TestServer() {
  if (server_) {
    EXPECT_TRUE(server_->Shutdown(std::chrono::seconds(20)));
  }
}

std::unique_ptr<httplib::Client> TestServer::Client(
    const std::string& token) const {
  auto c = std::make_unique<httplib::Client>(url());
  if (!token.empty()) c->set_bearer_token_auth(token);
  c->set_read_timeout(30, 0);
  c->set_write_timeout(30, 0);
  return c;
}

StatusOr<StoredSurvey> LoadSurvey(const std::filesystem::path& data_dir,
                                  const SurveyId& id) {
  RFS_ASSIGN_OR_RETURN(storage::DataDir dir,
                       storage::DataDir::Open(data_dir, /*create=*/false));
  storage::SurveyStore store(dir.db());
  RFS_ASSIGN_OR_RETURN(std::optional<storage::SurveyRecord> record,
                       store.Find(id));
  if (!record) return NotFoundError("no survey " + id.value());
  RFS_ASSIGN_OR_RETURN(
      storage::Statement key,
      dir.db().Prepare("SELECT key FROM surveys WHERE survey_id = ?"));
  RFS_RETURN_IF_ERROR(key.Bind(1, id.value()));
  RFS_ASSIGN_OR_RETURN(const bool found, key.Step());
  if (!found) return NotFoundError("no survey " + id.value());
  StoredSurvey out;
  out.record = *record;
  out.record.ingested_at = Time();
  RFS_ASSIGN_OR_RETURN(out.counts, store.CountStreams(key.ColumnInt64(0)));
  return out;
}

int64_t SurveyCount(const std::filesystem::path& data_dir) {
  auto dir = storage::DataDir::Open(data_dir, /*create=*/false);
  if (!dir.ok()) return -1;
  auto n = storage::SurveyStore(dir->db()).CountSurveys();
  return n.ok() ? *n : -1;
}

StatusOr<SurveyId> DirectIngest(const std::filesystem::path& bundle,
                                const std::filesystem::path& data_dir) {
  RFS_ASSIGN_OR_RETURN(storage::DataDir dir,
                       storage::DataDir::Open(data_dir, /*create=*/true));
  ingest::IngestOptions options;
  options.spool_dir = dir.spool_dir();
  options.now = Now();
  ingest::ValidationReport report;
  RFS_ASSIGN_OR_RETURN(
      ingest::IngestResult result,
      ingest::IngestBundle(bundle, dir.db(), dir.frames(), options, report));
  return result.survey.id;
}

std::filesystem::path MakeBundle(const std::filesystem::path& dir,
                                 const std::string& survey_id,
                                 double megabytes,
                                 uint32_t seed) {
  ingest::testing::SyntheticOptions o;
  o.rgb_bytes = 100'000;
  o.depth_bytes = 200'000;
  o.frames = std::max(1, static_cast<int>(megabytes * 1e6 / 300'000));
  o.duration_s = o.frames / 5.0 + 1;
  o.seed = seed;
  o.survey_id = survey_id;
  const auto path = dir / (survey_id + ".tar");
  auto written = ingest::testing::WriteSyntheticBundle(
      ingest::testing::MakeSyntheticSurvey(o), path);
  EXPECT_TRUE(written.ok()) << written.status();
  return path;
}

nlohmann::json Body(const httplib::Result& res) {
  if (!res) return nullptr;
  auto j = nlohmann::json::parse(res->body, nullptr, false);
  return j.is_discarded() ? nlohmann::json(nullptr) : j;
}

std::string ErrorCode(const httplib::Result& res) {
  const auto j = Body(res);
  if (j.is_object() && j.contains("error") && j["error"].is_object() &&
      j["error"].contains("code")) {
    return j["error"]["code"].get<std::string>();
  }
  return "";
}

std::string CreateUpload(httplib::Client& client,
                         uint64_t length,
                         const std::string& sha256_hex,
                         const std::string& filename) {
  httplib::Headers h = {{"Tus-Resumable", "1.0.0"},
                        {"Upload-Length", std::to_string(length)},
                        {"Upload-Metadata",
                         "filename " + Base64Encode(filename) + ",sha256 " +
                             Base64Encode(sha256_hex)}};
  auto res = client.Post("/api/v1/uploads", h, "", "text/plain");
  EXPECT_TRUE(res) << "no response";
  if (!res) return "";
  EXPECT_EQ(res->status, 201) << res->body;
  return res->get_header_value("Location");
}

httplib::Result PatchChunk(httplib::Client& client,
                           const std::string& path,
                           uint64_t offset,
                           std::string_view bytes,
                           const std::string& checksum) {
  httplib::Headers h = {{"Tus-Resumable", "1.0.0"},
                        {"Upload-Offset", std::to_string(offset)}};
  if (checksum == "sha256") {
    std::string digest;
    const std::string hex = storage::Sha256Hex(bytes);
    for (size_t i = 0; i < hex.size(); i += 2) {
      digest += static_cast<char>(std::stoi(hex.substr(i, 2), nullptr, 16));
    }
    h.emplace("Upload-Checksum", "sha256 " + Base64Encode(digest));
  } else if (!checksum.empty()) {
    h.emplace("Upload-Checksum", checksum);
  }
  return client.Patch(
      path, h, bytes.data(), bytes.size(), "application/offset+octet-stream");
}

nlohmann::json WaitForUpload(httplib::Client& client,
                             const std::string& path,
                             std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  nlohmann::json body;
  while (std::chrono::steady_clock::now() < deadline) {
    body = Body(client.Get(path));
    const std::string status =
        body.is_object() ? body.value("status", std::string()) : "";
    if (!status.empty() && status != "receiving" && status != "queued" &&
        status != "ingesting") {
      return body;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return body;
}

nlohmann::json WaitForJob(
    httplib::Client& client,
    int64_t job_id,
    const std::function<bool(const nlohmann::json&)>& done,
    std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  nlohmann::json body;
  while (std::chrono::steady_clock::now() < deadline) {
    body = Body(client.Get("/api/v1/jobs/" + std::to_string(job_id)));
    if (body.is_object() && done(body)) return body;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return body;
}

}  // namespace rfs::testing
