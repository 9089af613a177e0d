#ifndef RFS_SERVER_API_API_H_
#define RFS_SERVER_API_API_H_

#include <chrono>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "server/db_pool.h"
#include "server/http/http_server.h"
#include "server/http/metrics.h"
#include "server/jobs/job_runner.h"
#include "slam/variant.h"

namespace rfs::server::api {

// The REST resources other than uploads: health, metrics, surveys, jobs,
// runs (ViewerApi has the tiles and the viewer's files; the fingerprint maps
// are server/fingerprints').
// Thread-safe; the references must outlive it.
class Api {
 public:
  Api(DbPool& pool,
      jobs::JobRunner& runner,
      const slam::VariantCatalog& variants,
      http::Metrics& metrics,
      bool tls);

  void AddRoutes(http::HttpServer& server);

 private:
  void Health(http::Exchange& ex);
  // The probes a load balancer or systemd asks without a token; their bodies
  // say only {"status": ...}.
  void Healthz(http::Exchange& ex);
  void Readyz(http::Exchange& ex);
  // Why the server cannot serve now (the database or the data directory does
  // not answer), or ok.
  Status CheckReady();
  void MetricsText(http::Exchange& ex);
  void ListSurveys(http::Exchange& ex);
  void GetSurvey(http::Exchange& ex);
  void DeleteSurvey(http::Exchange& ex);
  void ListSurveyRuns(http::Exchange& ex);
  void ListJobs(http::Exchange& ex);
  void GetJob(http::Exchange& ex);
  void CancelJob(http::Exchange& ex);
  void CreateRun(http::Exchange& ex);
  void GetRun(http::Exchange& ex);
  void CompareRuns(http::Exchange& ex);
  void ListVariants(http::Exchange& ex);
  std::vector<std::string> VariantNames() const;
  void GetRunTrajectory(http::Exchange& ex);
  void GetRunArtifact(http::Exchange& ex);
  void GetSurveyGroundTruth(http::Exchange& ex);

  // Rendered survey list pages, valid while the database is unchanged: a
  // page is served again only when no connection has committed since it was
  // rendered (PRAGMA data_version on a connection of its own, which changes
  // with any other connection's commit, also another process's).
  struct ListCache {
    std::mutex mu;
    std::optional<storage::Database> probe;
    struct Page {
      int64_t version = -1;
      std::string body;
    };
    std::map<std::pair<int, int>, Page> pages;
  };
  // The probe's data_version, or nullopt when it cannot be read.
  std::optional<int64_t> DataVersion();

  DbPool& pool_;
  jobs::JobRunner& runner_;
  const slam::VariantCatalog& variants_;
  http::Metrics& metrics_;
  const bool tls_;
  const std::chrono::steady_clock::time_point started_;
  ListCache list_cache_;
};

// The leaves of a JSON value as (JSON pointer, value) pairs, for comparing
// run specs: {"a": {"b": 1}} gives ("/a/b", 1). Arrays are leaves.
std::vector<std::pair<std::string, nlohmann::json>> Leaves(
    const nlohmann::json& value);

}  // namespace rfs::server::api

#endif  // RFS_SERVER_API_API_H_
