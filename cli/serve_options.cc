#include "cli/serve_options.h"

#include <string>
#include <utility>

#include "cli/commands.h"

namespace rfs::cli {
namespace {

StatusOr<std::pair<std::string, int>> ParseListen(const std::string& text) {
  const size_t colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0) {
    return InvalidArgumentError("'" + text + "' is not HOST:PORT", "--listen");
  }
  std::string host = text.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  const std::string port_text = text.substr(colon + 1);
  if (port_text.empty() || port_text.size() > 5 ||
      port_text.find_first_not_of("0123456789") != std::string::npos ||
      std::stoi(port_text) > 65535) {
    return InvalidArgumentError("'" + port_text + "' is not a port (0-65535)",
                                "--listen");
  }
  return std::make_pair(host, std::stoi(port_text));
}

// The connection deadlines, as serve's flags.
void ConnectionOptionsFlags(CLI::App* c, server::http::ConnectionOptions& o) {
  c->add_option("--head-timeout",
                o.head_timeout_s,
                "Seconds a whole request head may take to arrive")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  c->add_option("--body-timeout",
                o.body_timeout_s,
                "Seconds a body may take, plus one per --min-body-rate bytes "
                "received")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  c->add_option("--min-body-rate",
                o.min_body_rate_bytes_per_s,
                "Bytes/s below which a body (or, for answers, "
                "--write-timeout's rule) times out")
      ->check(CLI::Range(1.0, 1e9))
      ->capture_default_str();
  c->add_option("--write-timeout",
                o.write_timeout_s,
                "Seconds an answer may take to be read, plus one per "
                "--min-body-rate bytes")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  c->add_option("--keep-alive-timeout",
                o.keep_alive_timeout_s,
                "Seconds an idle keep-alive connection stays open")
      ->check(CLI::Range(1.0, 3600.0))
      ->capture_default_str();
}

void ListenAndTlsFlags(CLI::App* c, ServeArgs& a) {
  server::ServerOptions& o = a.options;
  c->option_defaults()->group("Data and listening");
  AddStoreFlags(c, o.store, "The data directory (required)");
  c->add_option("--listen",
                a.listen,
                "HOST:PORT to listen on; port 0 picks a free one (the line "
                "'listening on URL' on stdout says which)")
      ->check(
          [](const std::string& text) -> std::string {
            auto parsed = ParseListen(text);
            return parsed.ok() ? "" : parsed.status().message();
          },
          "HOST:PORT")
      ->capture_default_str();
  c->option_defaults()->group("TLS");
  c->add_option(
       "--tls-cert", o.http.tls_cert_file, "PEM certificate: serve HTTPS")
      ->check(CLI::ExistingFile);
  c->add_option(
       "--tls-key", o.http.tls_key_file, "PEM private key of --tls-cert")
      ->check(CLI::ExistingFile);
}

void LimitFlags(CLI::App* c, ServeArgs& a) {
  server::ServerOptions& o = a.options;
  c->option_defaults()->group("Connections and limits");
  c->add_option("--workers",
                o.http.workers,
                "HTTP worker threads running handlers (idle connections and "
                "requests still arriving hold none)")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  c->add_option("--max-connections",
                o.http.max_connections,
                "Open connections at most (more get 503)")
      ->check(CLI::Range(16, 1 << 20))
      ->capture_default_str();
  c->add_option("--trusted-proxy",
                o.http.trusted_proxies,
                "A load balancer's address whose X-Forwarded-For names the "
                "client (repeatable; an array in the config file)");
  c->add_option("--max-connections-per-address",
                o.http.max_connections_per_address,
                "Open connections one client address may hold (more get 429)")
      ->check(CLI::Range(1, 1 << 20))
      ->capture_default_str();
  c->add_option("--max-upload-bytes",
                o.max_upload_bytes,
                "Largest bundle accepted (Upload-Length), e.g. 64GiB")
      ->transform(CLI::AsSizeValue(false))
      ->capture_default_str();
  c->add_option("--max-chunk-bytes",
                a.max_chunk_bytes,
                "Largest upload PATCH body, e.g. 64MiB")
      ->transform(CLI::AsSizeValue(false))
      ->check(CLI::Range(uint64_t{1} << 10, uint64_t{1} << 32))
      ->capture_default_str();
  c->add_option(
       "--max-body-bytes", a.max_body_bytes, "Largest JSON request body")
      ->transform(CLI::AsSizeValue(false))
      ->capture_default_str();
  ConnectionOptionsFlags(c, o.http.connection);
}

void JobAndUploadFlags(CLI::App* c, ServeArgs& a) {
  server::ServerOptions& o = a.options;
  c->option_defaults()->group("Jobs and uploads");
  c->add_option("--job-workers",
                o.job_workers,
                "Job worker threads (0: queue jobs without running them)")
      ->check(CLI::Range(0, 256))
      ->capture_default_str();
  c->add_option("--upload-lifetime",
                o.upload_lifetime_s,
                "Seconds an unfinished upload lives after its last chunk")
      ->check(CLI::Range(0.1, 1e8))
      ->capture_default_str();
  c->add_option("--upload-sweep",
                o.upload_sweep_s,
                "Seconds between looks for expired uploads")
      ->check(CLI::Range(0.05, 86400.0))
      ->capture_default_str();
  c->add_option("--gc-interval",
                o.gc_interval_s,
                "Seconds between garbage collections of the object store "
                "(0: none; rfsurvey gc runs one by hand)")
      ->check(CLI::Range(0.0, 365 * 86400.0))
      ->capture_default_str();
  c->add_option("--gc-grace",
                o.gc_grace_s,
                "Seconds an object no survey names is kept (it may belong "
                "to an ingest still running)")
      ->check(CLI::Range(0.0, 365 * 86400.0))
      ->capture_default_str();
  c->add_option("--job-stale-after",
                o.job_stale_after_s,
                "Seconds without a heartbeat after which another worker's "
                "running job is requeued")
      ->check(CLI::Range(1.0, 1e7))
      ->capture_default_str();
  c->add_option("--job-retry-base",
                o.job_retry_base_s,
                "Seconds before a failed job's first retry (doubling after)")
      ->check(CLI::Range(0.0, 86400.0))
      ->capture_default_str();
  c->add_option("--shutdown-grace",
                a.shutdown_grace_s,
                "Seconds requests and jobs get to finish on SIGINT/SIGTERM")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
}

void LogAndViewerFlags(CLI::App* c, ServeArgs& a) {
  server::ServerOptions& o = a.options;
  c->option_defaults()->group("Logging");
  c->add_option("--access-log",
                a.access_log,
                "Access log (JSON lines): a file, - for stderr, off")
      ->capture_default_str();
  c->add_option("--log-level",
                a.log_level,
                "trace, debug, info, warn, error (SIGHUP rereads it from the "
                "config file)")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}))
      ->capture_default_str();
  c->add_option("--log-format",
                a.log_format,
                "Server log: text (stderr), json (a JSON object per line on "
                "stderr), journal (systemd's journal, a priority per line), "
                "auto (journal under systemd, else text)")
      ->check(CLI::IsMember({"auto", "text", "json", "journal"}))
      ->capture_default_str();
  c->option_defaults()->group("Viewer and tiles");
  c->add_option("--web-dir",
                o.web_dir,
                "The web viewer's folder, served at / (app/ and vendor/; "
                "default: installed beside the binary, else the build "
                "tree's); '' serves none");
  c->add_option("--tile-cache-mb",
                a.tile_cache_mb,
                "MiB of rendered tiles kept in memory (also cached on disk "
                "under DATA/cache/tiles)")
      ->check(CLI::Range(0, 65536))
      ->capture_default_str();
}

}  // namespace

void AddServeOptions(CLI::App* c, ServeArgs& a) {
  ListenAndTlsFlags(c, a);
  LimitFlags(c, a);
  JobAndUploadFlags(c, a);
  LogAndViewerFlags(c, a);
  c->option_defaults()->group("Options");
}

const std::set<std::string>& ServeFileRefusedKeys() {
  static const std::set<std::string> kRefused = {"config", "help"};
  return kRefused;
}

StatusOr<server::ServerOptions> ResolveServeArgs(const ServeArgs& a) {
  server::ServerOptions o = a.options;
  if (o.store.data.empty()) {
    return InvalidArgumentError(
        "give the data directory (--data DIR, or data = \"DIR\" in the "
        "config file)",
        "--data");
  }
  if (o.http.tls_cert_file.empty() != o.http.tls_key_file.empty()) {
    return InvalidArgumentError(
        "give both --tls-cert and --tls-key, or none",
        o.http.tls_cert_file.empty() ? "--tls-cert" : "--tls-key");
  }
  RFS_ASSIGN_OR_RETURN(auto listen, ParseListen(a.listen));
  o.http.host = listen.first;
  o.http.port = listen.second;
  o.http.max_stream_bytes = a.max_chunk_bytes;
  o.http.connection.min_write_rate_bytes_per_s =
      o.http.connection.min_body_rate_bytes_per_s;
  o.http.max_body_bytes = a.max_body_bytes;
  o.access_log = a.access_log == "off" ? "" : a.access_log;
  o.tile_cache_bytes = a.tile_cache_mb << 20;
  return o;
}

}  // namespace rfs::cli
