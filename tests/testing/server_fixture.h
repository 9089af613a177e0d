#ifndef RFS_TESTS_TESTING_SERVER_FIXTURE_H_
#define RFS_TESTS_TESTING_SERVER_FIXTURE_H_

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/ids.h"
#include "core/status.h"
#include "core/testing/test_env.h"
#include "server/http/httplib_include.h"
#include "server/server.h"
#include "storage/survey_store.h"

namespace rfs::testing {

// One token of each scope in a data directory.
struct Tokens {
  std::string admin;
  std::string upload;
  std::string upload2;  // A second uploader (ownership checks).
  std::string analyst;
  std::string locate;
};

// Creates the data directory (when missing) and the tokens above.
Tokens CreateTokens(const std::filesystem::path& data_dir);

// The real server in this process, on an ephemeral loopback port with a
// temporary data directory, and tokens of every scope.
class TestServer {
 public:
  // `tweak` adjusts the options (job workers, limits, lifetimes) before the
  // server is created; `before_start` may register job kinds or variants.
  explicit TestServer(
      const std::function<void(server::ServerOptions&)>& tweak = nullptr,
      const std::function<void(server::Server&)>& before_start = nullptr);
  ~TestServer();

  server::Server& server() { return *server_; }
  const std::filesystem::path& data_dir() const { return data_dir_; }
  const std::filesystem::path& tmp() const { return tmp_.path(); }
  std::string url() const { return server_->url(); }
  int port() const { return server_->port(); }
  const Tokens& tokens() const { return tokens_; }

  // A client with this bearer token (none when empty).
  std::unique_ptr<httplib::Client> Client(const std::string& token) const;

 private:
  TempDir tmp_;
  std::filesystem::path data_dir_;
  Tokens tokens_;
  std::unique_ptr<server::Server> server_;
};

// The stored survey without its ingest time, and its stream row counts:
// what "the same survey" means in these tests.
struct StoredSurvey {
  storage::SurveyRecord record;
  storage::StreamCounts counts;
  friend bool operator==(const StoredSurvey&, const StoredSurvey&) = default;
};
StatusOr<StoredSurvey> LoadSurvey(const std::filesystem::path& data_dir,
                                  const SurveyId& id);
// How many surveys a data directory holds.
int64_t SurveyCount(const std::filesystem::path& data_dir);

// Ingests a bundle straight into a data directory (the reference an upload
// is compared with); returns its survey id.
StatusOr<SurveyId> DirectIngest(const std::filesystem::path& bundle,
                                const std::filesystem::path& data_dir);

// Writes a synthetic bundle of about `megabytes` (images of 100 and 200 kB).
std::filesystem::path MakeBundle(const std::filesystem::path& dir,
                                 const std::string& survey_id,
                                 double megabytes,
                                 uint32_t seed = 1);

// The parsed JSON body of a response (null when it is not JSON).
nlohmann::json Body(const httplib::Result& res);
// error.code of an error body, or "" when there is none.
std::string ErrorCode(const httplib::Result& res);

// tus helpers with the given client: POST (returns the upload path), PATCH.
std::string CreateUpload(httplib::Client& client,
                         uint64_t length,
                         const std::string& sha256_hex,
                         const std::string& filename = "b.tar");
httplib::Result PatchChunk(httplib::Client& client,
                           const std::string& path,
                           uint64_t offset,
                           std::string_view bytes,
                           const std::string& checksum = "sha256");

// Polls GET path until its JSON "status" is not receiving/queued/ingesting
// (or the timeout passes); returns the last body.
nlohmann::json WaitForUpload(httplib::Client& client,
                             const std::string& path,
                             std::chrono::milliseconds timeout);
// Polls GET /api/v1/jobs/{id} until `done(body)` holds.
nlohmann::json WaitForJob(
    httplib::Client& client,
    int64_t job_id,
    const std::function<bool(const nlohmann::json&)>& done,
    std::chrono::milliseconds timeout);

}  // namespace rfs::testing

#endif  // RFS_TESTS_TESTING_SERVER_FIXTURE_H_
