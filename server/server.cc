#include "server/server.h"

#include <fcntl.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <future>
#include <mutex>
#include <unordered_map>
#include <vector>

#include "server/api/api.h"
#include "server/auth/auth.h"
#include "server/db_pool.h"
#include "server/fingerprints/fingerprint_api.h"
#include "server/fingerprints/fingerprint_job.h"
#include "server/fingerprints/fingerprint_routes.h"
#include "server/fingerprints/fingerprint_service.h"
#include "server/fingerprints/locator.h"
#include "server/http/metrics.h"
#include "server/jobs/ingest_job.h"
#include "server/periodic_task.h"
#include "server/runs/run_job.h"
#include "server/tiles/tile_http.h"
#include "server/tus/tus_service.h"
#include "storage/data_dir.h"
#include "storage/job_store.h"
#include "storage/object_gc.h"
#include "storage/store_metrics.h"

namespace rfs::server {

namespace {

// Tokens seen in the last second, so that a request does not need a
// database lookup. A revoked token keeps working for at most kTtl on a
// running server (docs/api.md, "Auth"). Thread-safe.
class TokenCache {
 public:
  static constexpr std::chrono::milliseconds kTtl{1000};

  std::optional<auth::Principal> Find(std::string_view token) {
    const auto now = std::chrono::steady_clock::now();
    std::lock_guard lock(mu_);
    auto it = entries_.find(std::string(token));
    if (it == entries_.end() || it->second.expires < now) return std::nullopt;
    return it->second.who;
  }
  void Put(std::string_view token, const auth::Principal& who) {
    std::lock_guard lock(mu_);
    if (entries_.size() >= 4096) entries_.clear();
    entries_[std::string(token)] = {who,
                                    std::chrono::steady_clock::now() + kTtl};
  }
  void Clear() {
    std::lock_guard lock(mu_);
    entries_.clear();
  }

 private:
  struct Entry {
    auth::Principal who;
    std::chrono::steady_clock::time_point expires;
  };
  std::mutex mu_;
  std::unordered_map<std::string, Entry> entries_;
};

}  // namespace

struct Server::Impl {
  ServerOptions options;
  std::unique_ptr<TokenCache> tokens = std::make_unique<TokenCache>();
  int lock_fd = -1;
  std::unique_ptr<DbPool> pool;
  http::Metrics metrics;
  jobs::JobKindRegistry kinds;
  const slam::VariantCatalog* variants = nullptr;
  std::unique_ptr<jobs::JobRunner> runner;
  std::unique_ptr<tus::TusService> tus;
  std::unique_ptr<api::Api> api;
  std::unique_ptr<api::ViewerApi> viewer;
  std::shared_ptr<fingerprints::FingerprintService> fingerprints;
  std::unique_ptr<fingerprints::FingerprintRoutes> fingerprint_routes;
  std::unique_ptr<fingerprints::FingerprintApi> fingerprint_api;
  std::unique_ptr<http::HttpServer> http;
  PeriodicTask gc;
  int port = 0;
  bool started = false;
  bool shut_down = false;
  bool clean = true;

  ~Impl() {
    if (lock_fd >= 0) ::close(lock_fd);
  }
};

namespace {

StatusOr<std::shared_ptr<spdlog::logger>> MakeAccessLog(
    const std::string& where) {
  if (where.empty()) return std::shared_ptr<spdlog::logger>();
  std::shared_ptr<spdlog::logger> log;
  try {
    if (where == "-") {
      log = std::make_shared<spdlog::logger>(
          "access", std::make_shared<spdlog::sinks::stderr_sink_mt>());
    } else {
      log = std::make_shared<spdlog::logger>(
          "access",
          std::make_shared<spdlog::sinks::basic_file_sink_mt>(where, false));
    }
  } catch (const spdlog::spdlog_ex& e) {
    return IoError(std::string("cannot open the access log: ") + e.what(),
                   where);
  }
  log->set_pattern("%v");
  log->flush_on(spdlog::level::info);
  return log;
}

}  // namespace

Server::Server(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Server::~Server() {
  if (!impl_) return;
  if (impl_->started && !impl_->shut_down) Shutdown(std::chrono::seconds(30));
  if (!impl_->clean) {
    // Threads still use the parts: the process is about to exit.
    (void)impl_.release();
  }
}

namespace {

// Creates the data directory (and an embedded database) when missing and
// takes the directory's exclusive lock (held by impl.lock_fd until the server
// goes).
Status LockDataDir(Server::Impl& impl, const storage::StoreLocation& store) {
  {
    RFS_ASSIGN_OR_RETURN(storage::DataDir dir,
                         storage::DataDir::Open(store, /*create=*/true));
  }
  const std::filesystem::path& root = store.data;
  const auto lock_path = root / "serve.lock";
  impl.lock_fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (impl.lock_fd < 0) {
    return IoError(
        std::string("cannot open the lock file: ") + std::strerror(errno),
        lock_path.string());
  }
  if (::flock(impl.lock_fd, LOCK_EX | LOCK_NB) != 0) {
    return FailedPreconditionError("another rfsurvey serve is using " +
                                   root.string());
  }
  return Status::Ok();
}

// The database pool, and the job queue's gauge in /metrics over it.
void OpenPool(Server::Impl& impl, const ServerOptions& options) {
  storage::OpenOptions db_options;
  db_options.busy_timeout_ms = options.db_busy_timeout_ms;
  db_options.create_if_missing = false;
  impl.pool = std::make_unique<DbPool>(
      options.store, db_options, static_cast<size_t>(options.http.workers) + 8);
  DbPool* pool = impl.pool.get();
  impl.metrics.AddCollector([pool](std::string& out) {
    const DbPool::Counts counts = pool->counts();
    out +=
        "# HELP rfs_db_pool_connections The database pool's connections.\n"
        "# TYPE rfs_db_pool_connections gauge\n"
        "rfs_db_pool_connections{state=\"idle\"} " +
        std::to_string(counts.idle) +
        "\nrfs_db_pool_connections{state=\"in_use\"} " +
        std::to_string(counts.in_use) + "\n";
    storage::StoreMetrics::Global().Render(out);
  });
  impl.metrics.AddCollector([pool](std::string& out) {
    auto lease = pool->Acquire();
    if (!lease.ok()) return;
    auto counts = storage::JobStore(lease->db()).CountByKindAndState();
    if (!counts.ok()) return;
    out +=
        "# HELP rfs_jobs Jobs in the queue by kind and state.\n"
        "# TYPE rfs_jobs gauge\n";
    for (const auto& [key, n] : *counts) {
      out += "rfs_jobs{kind=\"" + http::Metrics::EscapeLabel(key.first) +
             "\",state=\"" + std::string(storage::JobStateName(key.second)) +
             "\"} " + std::to_string(n) + "\n";
    }
  });
}

// The built-in job kinds (ingest, the SLAM variants' runs, fingerprint map
// builds), the fingerprint service they feed, and the runner over them.
Status StartJobs(Server::Impl& impl,
                 const ServerOptions& options,
                 const jobs::IngestJobOptions& ingest) {
  RFS_RETURN_IF_ERROR(
      impl.kinds.Register(jobs::MakeIngestJobKind(options.store.data, ingest)));
  impl.variants =
      options.variants != nullptr ? options.variants : &slam::BuiltInVariants();
  RFS_RETURN_IF_ERROR(
      runs::RegisterRunKinds(*impl.variants, *impl.pool, impl.kinds));
  impl.fingerprints =
      std::make_shared<fingerprints::FingerprintService>(*impl.pool);
  RFS_RETURN_IF_ERROR(fingerprints::RegisterFingerprintJobKind(
      *impl.pool, impl.fingerprints, impl.kinds));

  jobs::RunnerOptions runner;
  runner.workers = options.job_workers;
  runner.heartbeat_interval_s = options.job_heartbeat_s;
  runner.poll_interval_s = options.job_poll_s;
  runner.stale_after_s = options.job_stale_after_s;
  runner.retry_base_s = options.job_retry_base_s;
  runner.instance_id = jobs::MakeInstanceId();
  impl.runner =
      std::make_unique<jobs::JobRunner>(*impl.pool, impl.kinds, runner);
  return Status::Ok();
}

// The parts that answer requests: tus uploads, the REST API, the viewer,
// the fingerprint routes (the viewer's tiles and theirs from one cache).
void MakeRouteSets(Server::Impl& impl,
                   const ServerOptions& options,
                   const jobs::IngestJobOptions& ingest) {
  tus::TusOptions tus;
  tus.max_upload_bytes = options.max_upload_bytes;
  tus.max_chunk_bytes = options.http.max_stream_bytes;
  tus.upload_lifetime_s = options.upload_lifetime_s;
  tus.sweep_interval_s = options.upload_sweep_s;
  tus.fsync_chunks = options.fsync_chunks;
  tus.ingest_max_attempts = ingest.max_attempts;
  impl.tus = std::make_unique<tus::TusService>(
      *impl.pool, impl.metrics, *impl.runner, tus);

  impl.api = std::make_unique<api::Api>(*impl.pool,
                                        *impl.runner,
                                        *impl.variants,
                                        impl.metrics,
                                        !options.http.tls_cert_file.empty());

  tiles::TileCacheOptions tile_cache;
  tile_cache.memory_bytes = options.tile_cache_bytes;
  tile_cache.disk_dir = options.store.data / "cache" / "tiles";
  auto tiles = std::make_shared<tiles::TileResponder>(std::move(tile_cache));
  api::ViewerOptions viewer;
  viewer.web_dir = options.web_dir;
  impl.fingerprint_routes = std::make_unique<fingerprints::FingerprintRoutes>(
      options.fingerprint_maps
          ? options.fingerprint_maps
          : std::shared_ptr<tiles::FingerprintTileSource>(impl.fingerprints),
      options.locator
          ? options.locator
          : std::shared_ptr<fingerprints::Locator>(impl.fingerprints),
      viewer.heatmap,
      tiles);
  impl.viewer = std::make_unique<api::ViewerApi>(
      *impl.pool, std::move(viewer), std::move(tiles));
  impl.fingerprint_api = std::make_unique<fingerprints::FingerprintApi>(
      *impl.pool, *impl.runner, impl.fingerprints);
}

// The HTTP front: tokens through the cache, then the database; the access
// log; answers that never name the server's own folders.
Status MakeHttp(Server::Impl& impl, const ServerOptions& options) {
  RFS_ASSIGN_OR_RETURN(std::shared_ptr<spdlog::logger> access,
                       MakeAccessLog(options.access_log));
  impl.http = std::make_unique<http::HttpServer>(
      options.http,
      [pool = impl.pool.get(), cache = impl.tokens.get()](
          std::string_view token) -> StatusOr<std::optional<auth::Principal>> {
        if (auto hit = cache->Find(token)) return hit;
        RFS_ASSIGN_OR_RETURN(DbPool::Lease lease, pool->Acquire());
        RFS_ASSIGN_OR_RETURN(std::optional<auth::Principal> who,
                             auth::Authenticate(lease.db(), token));
        if (who) cache->Put(token, *who);
        return who;
      },
      impl.metrics,
      std::move(access));
  for (const std::filesystem::path& folder :
       {options.store.data, options.web_dir}) {
    if (folder.empty()) continue;
    std::error_code ec;
    http::RedactInAnswers(std::filesystem::absolute(folder, ec).string());
    const auto canonical = std::filesystem::weakly_canonical(folder, ec);
    if (!ec) http::RedactInAnswers(canonical.string());
  }
  return Status::Ok();
}

// One garbage collection of the object store, logged.
void CollectGarbage(DbPool& pool, double grace_s) {
  auto lease = pool.Acquire();
  if (!lease.ok()) {
    spdlog::warn("gc: {}", lease.status().ToString());
    return;
  }
  storage::ObjectGcOptions options;
  options.grace = Duration::FromSeconds(grace_s);
  options.now = Now();
  auto report = storage::CollectObjectGarbage(
      lease->db(), lease->dir().frames(), options);
  if (!report.ok()) {
    spdlog::warn("gc: {}", report.status().ToString());
    return;
  }
  spdlog::info(
      "gc: {} objects, {} referenced, {} young kept; removed {} ({} bytes)",
      report->listed,
      report->referenced,
      report->young,
      report->removed,
      report->removed_bytes);
}

}  // namespace

StatusOr<std::unique_ptr<Server>> Server::Create(const ServerOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  RFS_RETURN_IF_ERROR(LockDataDir(*impl, options.store));
  OpenPool(*impl, options);
  const jobs::IngestJobOptions ingest{};
  RFS_RETURN_IF_ERROR(StartJobs(*impl, options, ingest));
  MakeRouteSets(*impl, options, ingest);
  RFS_RETURN_IF_ERROR(MakeHttp(*impl, options));
  // The route table lists them in this order.
  impl->tus->AddRoutes(*impl->http);
  impl->api->AddRoutes(*impl->http);
  impl->viewer->AddRoutes(*impl->http);
  impl->fingerprint_routes->AddRoutes(*impl->http);
  impl->fingerprint_api->AddRoutes(*impl->http);
  RFS_ASSIGN_OR_RETURN(impl->port, impl->http->Bind());
  return std::unique_ptr<Server>(new Server(std::move(impl)));
}

std::filesystem::path ServerOptions::DefaultWebDir() {
  namespace fs = std::filesystem;
  std::vector<fs::path> candidates;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
#ifdef RFS_WEB_DIR_FROM_BIN
  if (!ec) {
    candidates.push_back(
        (exe.parent_path() / RFS_WEB_DIR_FROM_BIN).lexically_normal());
  }
#endif
#ifdef RFS_BUILD_WEB_DIR
  candidates.push_back(RFS_BUILD_WEB_DIR);
#endif
  for (const fs::path& dir : candidates) {
    if (fs::is_regular_file(dir / "app" / "index.html", ec)) return dir;
  }
  // None is there: the installed place, which the warning at startup names.
  return candidates.empty() ? fs::path() : candidates.front();
}

jobs::JobKindRegistry& Server::job_kinds() { return impl_->kinds; }

Status Server::Start() {
  if (impl_->started) return FailedPreconditionError("already started");
  RFS_RETURN_IF_ERROR(impl_->tus->Recover());
  RFS_RETURN_IF_ERROR(impl_->fingerprints->Refresh());
  RFS_ASSIGN_OR_RETURN(storage::RequeueSummary requeued,
                       impl_->runner->Start());
  if (!requeued.requeued.empty() || !requeued.failed.empty() ||
      !requeued.cancelled.empty()) {
    spdlog::warn(
        "jobs left running by a previous server: {} requeued, {} failed "
        "(no attempts left), {} cancelled",
        requeued.requeued.size(),
        requeued.failed.size(),
        requeued.cancelled.size());
  }
  impl_->tus->StartSweeper();
  if (impl_->options.gc_interval_s > 0) {
    impl_->gc.Start(
        std::chrono::milliseconds(
            static_cast<int64_t>(impl_->options.gc_interval_s * 1000)),
        [pool = impl_->pool.get(), grace = impl_->options.gc_grace_s] {
          CollectGarbage(*pool, grace);
        });
  }
  impl_->http->Start();
  impl_->started = true;
  return Status::Ok();
}

bool Server::Shutdown(std::chrono::milliseconds grace) {
  if (impl_->shut_down) return impl_->clean;
  impl_->shut_down = true;
  if (!impl_->started) return true;
  // Requests and jobs wind down side by side, within the same grace.
  auto jobs_done = std::async(
      std::launch::async, [this, grace] { return impl_->runner->Stop(grace); });
  const bool http_done = impl_->http->Stop(grace);
  const bool runner_done = jobs_done.get();
  impl_->tus->StopSweeper();
  impl_->gc.Stop();
  impl_->clean = http_done && runner_done;
  return impl_->clean;
}

void Server::ForgetCachedTokens() { impl_->tokens->Clear(); }

int Server::port() const { return impl_->port; }

std::string Server::url() const {
  return std::string(impl_->http->tls() ? "https://" : "http://") +
         impl_->options.http.host + ":" + std::to_string(impl_->port);
}

std::vector<http::RouteInfo> Server::Routes() const {
  return impl_->http->Routes();
}

std::string Server::ServeBuffered(std::string bytes) {
  return impl_->http->ServeBuffered(std::move(bytes));
}

const std::string& Server::instance_id() const {
  return impl_->runner->instance_id();
}

}  // namespace rfs::server
