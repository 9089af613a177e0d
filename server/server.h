#ifndef RFS_SERVER_SERVER_H_
#define RFS_SERVER_SERVER_H_

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/status.h"
#include "server/api/viewer_api.h"
#include "server/fingerprints/locator.h"
#include "server/http/http_server.h"
#include "server/jobs/job_runner.h"
#include "server/tiles/fingerprint_source.h"
#include "slam/variant.h"
#include "storage/store_location.h"

namespace rfs::server {

struct ServerOptions {
  // Where the metadata and objects live; its data directory (required: the
  // spool, uploads in progress, the tile cache and the lock) and a SQLite
  // database are created when missing.
  storage::StoreLocation store;
  http::HttpOptions http;
  int job_workers = 2;  // 0: jobs are queued but not run by this server.
  // The SLAM variants runs may name; null: slam::BuiltInVariants(). Must
  // outlive the server.
  const slam::VariantCatalog* variants = nullptr;
  double job_heartbeat_s = 1.0;
  // Idle workers look for jobs enqueued by other processes this often.
  double job_poll_s = 1.0;
  double job_stale_after_s = 300;
  double job_retry_base_s = 2.0;
  // The object store's garbage collection (storage/object_gc.h): every
  // gc_interval_s (0: never; the first one interval after start), objects no
  // row names that are older than gc_grace_s are deleted.
  double gc_interval_s = 24 * 3600;
  double gc_grace_s = 24 * 3600;
  uint64_t max_upload_bytes = 64ull << 30;
  double upload_lifetime_s = 24 * 3600;
  double upload_sweep_s = 30;
  bool fsync_chunks = true;
  // How long a request may wait for SQLite's write lock (an ingest holds it
  // for a whole bundle).
  int db_busy_timeout_ms = 30'000;
  // Where access log lines go: a file path, "-" for stderr, "" for none.
  std::string access_log = "-";
  // The web viewer's folder, served at / (DefaultWebDir()); empty serves no
  // viewer.
  std::filesystem::path web_dir = DefaultWebDir();
  // PNG bytes of rendered tiles kept in memory; they are also kept on disk
  // under DATA/cache/tiles.
  uint64_t tile_cache_bytes = 64ull << 20;
  // The fingerprint maps and the localiser the viewer, the AP heatmap tiles
  // and POST /api/v1/locate use; without them those routes answer 501.
  std::shared_ptr<tiles::FingerprintTileSource> fingerprint_maps;
  std::shared_ptr<fingerprints::Locator> locator;

  // The viewer installed beside the binary (bin/../share/rfsurvey/web) when
  // it is there, else the build tree's build/web, else the installed place.
  static std::filesystem::path DefaultWebDir();
};

// rfsurvey serve: the data directory, the HTTP API, the tus uploads and the
// job runner, wired together. Owns everything; not copyable. One server per
// data directory at a time (an exclusive lock on DATA/serve.lock).
class Server {
 public:
  // Creates the data directory and database when missing, takes the lock,
  // registers the built-in job kinds and the routes, and binds the socket.
  // kFailedPrecondition when another server holds the data directory or the
  // address is taken; errors of DataDir::Open otherwise.
  static StatusOr<std::unique_ptr<Server>> Create(const ServerOptions& options);
  ~Server();

  // Before Start: where modules (and tests) add job kinds and run variants.
  jobs::JobKindRegistry& job_kinds();
  // Recovers uploads and orphaned jobs, then starts the workers and the
  // listener.
  Status Start();

  // Stops accepting, lets requests in flight finish and asks running jobs to
  // stop, all within `grace`; interrupted jobs go back to the queue. True when
  // everything stopped in time (false: threads are still running and the
  // process must exit without destroying the server).
  bool Shutdown(std::chrono::milliseconds grace);

  // Forgets the tokens seen in the last second, so that a token revoked
  // just now stops working at once (SIGHUP does this). Thread-safe.
  void ForgetCachedTokens();

  int port() const;
  // "http://127.0.0.1:PORT" (https with TLS).
  std::string url() const;
  // Every route the server answers, for docs/openapi.yaml's check.
  std::vector<http::RouteInfo> Routes() const;
  const std::string& instance_id() const;

  // Serves raw request bytes as one connection would be served, in this
  // thread (http::HttpServer::ServeBuffered): the fuzz target's way in.
  std::string ServeBuffered(std::string bytes);

  struct Impl;

 private:
  explicit Server(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace rfs::server

#endif  // RFS_SERVER_SERVER_H_
