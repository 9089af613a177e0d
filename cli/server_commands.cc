// rfsurvey serve, token, upload: the server, its tokens and the recorder's
// upload client.
#include <signal.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <set>
#include <string>

#include "cli/app.h"
#include "cli/commands.h"
#include "cli/config_file.h"
#include "cli/serve_options.h"
#include "cli/service.h"
#include "core/time.h"
#include "server/auth/auth.h"
#include "server/server.h"
#include "server/upload/upload_client.h"
#include "storage/data_dir.h"
#include "storage/token_store.h"

namespace rfs::cli {
namespace {

// SIGHUP: the token cache is dropped and the log level reread from the
// config file (unless --log-level was given); other changed keys are named,
// and take effect at the next start. A file that no longer parses changes
// nothing.
void Reload(const CLI::App& running,
            const ServeArgs& a,
            const std::set<std::string>& given,
            server::Server& srv,
            std::string& log_level) {
  NotifyService("RELOADING=1");
  srv.ForgetCachedTokens();
  if (!a.config.empty()) {
    CLI::App scratch;
    ServeArgs fresh;
    AddServeOptions(&scratch, fresh);
    auto applied =
        ApplyConfigFile(scratch, a.config, given, ServeFileRefusedKeys());
    if (!applied.ok()) {
      spdlog::error("SIGHUP: keeping the settings in use: {}",
                    applied.status().ToString());
    } else {
      if (given.count("log-level") == 0) log_level = fresh.log_level;
      std::string changed;
      for (const CLI::Option* opt : scratch.get_options()) {
        if (opt->get_lnames().empty()) continue;
        const std::string& name = opt->get_lnames().front();
        if (name == "log-level" || given.count(name) != 0) continue;
        const CLI::Option* now = running.get_option_no_throw("--" + name);
        if (now != nullptr && now->results() != opt->results()) {
          changed += (changed.empty() ? "" : ", ") + name;
        }
      }
      if (!changed.empty()) {
        spdlog::warn("SIGHUP: {} changed in {}; restart to apply",
                     changed,
                     a.config.string());
      }
    }
  }
  spdlog::default_logger()->set_level(spdlog::level::from_str(log_level));
  spdlog::info("SIGHUP: token cache cleared; log level {}", log_level);
  NotifyService("READY=1");
}

int RunServe(CLI::App& command, ServeArgs& a) {
  // The command line wins over the file, now and on every reload.
  const std::set<std::string> given = GivenOptions(command);
  if (!a.config.empty()) {
    auto applied =
        ApplyConfigFile(command, a.config, given, ServeFileRefusedKeys());
    if (!applied.ok()) return ReportError(applied.status());
  }
  auto resolved = ResolveServeArgs(a);
  if (!resolved.ok()) return ReportError(resolved.status());
  const server::ServerOptions& o = *resolved;
  std::string log_level = a.log_level;
  // Server logs go to stderr (or the journal): stdout carries only the
  // "listening on" line.
  SetUpServerLog(a.log_format, log_level);
  if (!o.web_dir.empty() &&
      !std::filesystem::exists(o.web_dir / "app" / "index.html")) {
    spdlog::warn(
        "no web viewer at {} (app/index.html is missing): / answers 404",
        o.web_dir.string());
  }

  // Signals are taken by sigwait below; every thread started from here on
  // inherits the mask, so none of them is interrupted by them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  ::signal(SIGPIPE, SIG_IGN);

  auto srv = server::Server::Create(o);
  if (!srv.ok()) return ReportError(srv.status());
  if (Status s = (*srv)->Start(); !s.ok()) return ReportError(s);
  spdlog::info("serving {} on {} ({} HTTP workers, {} job workers)",
               o.store.Describe(),
               (*srv)->url(),
               o.http.workers,
               o.job_workers);
  std::printf("listening on %s\n", (*srv)->url().c_str());
  std::fflush(stdout);
  NotifyService("READY=1\nSTATUS=serving " + (*srv)->url());

  int signal_number = 0;
  while (sigwait(&signals, &signal_number) == 0 && signal_number == SIGHUP) {
    Reload(command, a, given, **srv, log_level);
  }
  NotifyService("STOPPING=1");
  spdlog::info("{}: shutting down (grace {:.1f} s)",
               signal_number == SIGINT ? "SIGINT" : "SIGTERM",
               a.shutdown_grace_s);
  const bool clean = (*srv)->Shutdown(std::chrono::milliseconds(
      static_cast<int64_t>(a.shutdown_grace_s * 1000)));
  if (!clean) {
    // Work still running is abandoned safely: uncommitted transactions roll
    // back, unacknowledged upload bytes are cut off at the next start and
    // running jobs are requeued then.
    spdlog::warn("grace period over; abandoning the work still in flight");
    spdlog::shutdown();
    std::fflush(nullptr);
    _exit(kExitOk);
  }
  srv->reset();
  spdlog::info("stopped");
  return kExitOk;
}

void RegisterServe(CommandRegistry& registry) {
  auto a = std::make_shared<ServeArgs>();
  CLI::App* c = registry.AddReading(
      nullptr,
      "serve",
      "Run the HTTP API and job workers on a data directory (created on first "
      "start); SIGINT or SIGTERM stop it gracefully, SIGHUP drops the token "
      "cache and rereads the log level",
      [a](CLI::App& command) { return RunServe(command, *a); });
  c->add_option("--config",
                a->config,
                "A TOML file of these flags: each is a key of the same "
                "name (head-timeout = 10); flags given here override it. "
                "`rfsurvey config check FILE` checks one")
      ->check(CLI::ExistingFile);
  AddServeOptions(c, *a);
}

void RegisterTokens(CommandRegistry& registry) {
  struct Args {
    storage::StoreLocation data_dir;
    std::string scope;
    std::string name;
    bool all = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* group = registry.AddGroup(
      "token", "API tokens: create (shown once), list, revoke");
  CLI::App* create = registry.Add(
      group,
      "create",
      "Create a token and print it once; only its SHA-256 is stored",
      [a]() -> int {
        auto scope = storage::ParseTokenScope(a->scope);
        if (!scope.ok()) return ReportError(scope.status());
        auto dir = storage::DataDir::Open(a->data_dir, /*create=*/true);
        if (!dir.ok()) return ReportError(dir.status());
        auto token = server::auth::CreateToken(dir->db(), a->name, *scope);
        if (!token.ok()) return ReportError(token.status());
        std::printf("%s\n", token->secret.c_str());
        std::fprintf(stderr,
                     "token '%s' (scope %s, id %lld) created; it is shown "
                     "only this once\n",
                     a->name.c_str(),
                     a->scope.c_str(),
                     static_cast<long long>(token->key));
        return kExitOk;
      });
  create->add_option("--scope", a->scope, "upload, analyst, locate or admin")
      ->required()
      ->check(CLI::IsMember({"upload", "analyst", "locate", "admin"}));
  create->add_option("--name", a->name, "A name for people: robot-1, alice")
      ->required();
  AddStoreFlags(create, a->data_dir);

  CLI::App* list = registry.Add(
      group, "list", "List tokens (never their secrets)", [a]() -> int {
        auto dir = storage::DataDir::Open(a->data_dir, /*create=*/false);
        if (!dir.ok()) return ReportError(dir.status());
        auto tokens = storage::TokenStore(dir->db()).List(a->all);
        if (!tokens.ok()) return ReportError(tokens.status());
        std::printf("%-5s %-24s %-8s %-27s %s\n",
                    "id",
                    "name",
                    "scope",
                    "created",
                    "revoked");
        for (const auto& t : *tokens) {
          std::printf("%-5lld %-24s %-8s %-27s %s\n",
                      static_cast<long long>(t.key),
                      t.name.c_str(),
                      std::string(storage::TokenScopeName(t.scope)).c_str(),
                      Rfc3339(t.created_at).c_str(),
                      t.revoked_at ? Rfc3339(*t.revoked_at).c_str() : "-");
        }
        return kExitOk;
      });
  AddStoreFlags(list, a->data_dir);
  list->add_flag("--all", a->all, "Include revoked tokens");

  CLI::App* revoke = registry.Add(
      group, "revoke", "Revoke the active token with this name", [a]() -> int {
        auto dir = storage::DataDir::Open(a->data_dir, /*create=*/false);
        if (!dir.ok()) return ReportError(dir.status());
        const Status s = storage::TokenStore(dir->db()).Revoke(a->name, Now());
        if (!s.ok()) return ReportError(s);
        std::printf("revoked token '%s'\n", a->name.c_str());
        return kExitOk;
      });
  revoke->add_option("name", a->name, "The token's name")->required();
  AddStoreFlags(revoke, a->data_dir);
}

std::string Megabytes(uint64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f", static_cast<double>(bytes) / 1e6);
  return buf;
}

struct UploadArgs {
  std::string bundle;
  server::upload::UploadClientOptions options;
  bool no_wait = false;
  bool insecure = false;
  bool quiet = false;
};

// Progress on stderr, at most one line per 500 ms of one phase (2 s while
// the server ingests) so that a slow link does not flood the terminal; the
// line that completes the upload always shows.
class UploadProgressPrinter {
 public:
  void Print(const server::upload::UploadProgress& p) {
    const auto now = std::chrono::steady_clock::now();
    const bool done = p.acknowledged_bytes == p.total_bytes;
    if (p.phase == last_phase_ && !done &&
        now - last_ < std::chrono::milliseconds(500)) {
      return;
    }
    if (p.phase == last_phase_ && p.phase == "ingesting" &&
        now - last_ < std::chrono::seconds(2)) {
      return;
    }
    last_ = now;
    last_phase_ = p.phase;
    if (p.phase == "uploading" || p.phase == "retrying") {
      std::fprintf(
          stderr,
          "upload: %s/%s MB (%3.0f%%) %6.1f MB/s ETA %s%s%s\n",
          Megabytes(p.acknowledged_bytes).c_str(),
          Megabytes(p.total_bytes).c_str(),
          100.0 * static_cast<double>(p.acknowledged_bytes) /
              static_cast<double>(std::max<uint64_t>(1, p.total_bytes)),
          p.rate_bytes_per_s / 1e6,
          p.eta_s < 0 ? "?"
                      : (std::to_string(static_cast<int>(p.eta_s + 0.5)) + " s")
                            .c_str(),
          p.note.empty() ? "" : "; retrying after: ",
          p.note.c_str());
    } else {
      std::fprintf(stderr,
                   "upload: %s%s%s\n",
                   p.phase.c_str(),
                   p.note.empty() ? "" : " ",
                   p.note.c_str());
    }
  }

 private:
  std::chrono::steady_clock::time_point last_ =
      std::chrono::steady_clock::now() - std::chrono::seconds(1);
  std::string last_phase_;
};

int ReportUpload(const server::upload::UploadResult& r, bool waited) {
  if (!r.status.ok()) {
    const int code = ReportError(r.status);
    if (!r.upload_url.empty()) {
      std::fprintf(stderr, "rfsurvey: upload URL %s\n", r.upload_url.c_str());
    }
    return r.unavailable ? kExitUnavailable : code;
  }
  std::fprintf(stderr,
               "upload: %s MB in %.1f s (%s MB sent, %d retries, %d "
               "restarts%s)\n",
               Megabytes(r.length_bytes).c_str(),
               r.upload_seconds,
               Megabytes(r.sent_bytes).c_str(),
               r.failures,
               r.restarts,
               r.resumed ? ", resumed an earlier upload" : "");
  if (!waited) {
    std::printf("uploaded %s (job %lld)\n",
                r.upload_url.c_str(),
                static_cast<long long>(r.job_id.value_or(0)));
  } else if (r.already_present) {
    std::printf("survey %s was already stored from this bundle (job %lld)\n",
                r.survey_id.c_str(),
                static_cast<long long>(r.job_id.value_or(0)));
  } else {
    std::printf("ingested survey %s (job %lld)\n",
                r.survey_id.c_str(),
                static_cast<long long>(r.job_id.value_or(0)));
  }
  return kExitOk;
}

int RunUpload(const UploadArgs& a) {
  server::upload::UploadClientOptions o = a.options;
  if (o.token.empty()) {
    if (const char* env = std::getenv("RFSURVEY_TOKEN")) o.token = env;
  }
  if (o.token.empty()) {
    return ReportError(InvalidArgumentError(
        "give a token with --token or $RFSURVEY_TOKEN", "--token"));
  }
  if (o.min_chunk_bytes > o.chunk_bytes) o.min_chunk_bytes = o.chunk_bytes;
  o.wait_for_ingest = !a.no_wait;
  o.verify_tls = !a.insecure;
  ::signal(SIGPIPE, SIG_IGN);
  UploadProgressPrinter printer;
  if (!a.quiet) {
    o.on_progress = [&printer](const server::upload::UploadProgress& p) {
      printer.Print(p);
    };
  }
  return ReportUpload(server::upload::UploadBundle(a.bundle, o),
                      o.wait_for_ingest);
}

// `upload`'s options: the link, its retries and timeouts, TLS.
void AddUploadOptions(CLI::App* c, UploadArgs& a) {
  server::upload::UploadClientOptions& o = a.options;
  c->add_option("bundle", a.bundle, "The bundle (.tar or .tar.zst)")
      ->required();
  c->add_option(
       "--server", o.server_url, "http(s)://HOST:PORT of rfsurvey serve")
      ->required();
  c->add_option("--token",
                o.token,
                "Bearer token with the upload scope (default $RFSURVEY_TOKEN)");
  c->add_option("--chunk-size", o.chunk_bytes, "Bytes per request, e.g. 8MiB")
      ->transform(CLI::AsSizeValue(false))
      ->check(CLI::Range(uint64_t{1} << 10, uint64_t{1} << 32))
      ->capture_default_str();
  c->add_option("--min-chunk-size",
                o.min_chunk_bytes,
                "Smallest chunk after failures shrink it")
      ->transform(CLI::AsSizeValue(false))
      ->capture_default_str();
  c->add_option("--give-up-after",
                o.give_up_after_s,
                "Seconds without one successful request before giving up "
                "(exit 5)")
      ->check(CLI::Range(0.1, 1e7))
      ->capture_default_str();
  c->add_option("--backoff-initial", o.initial_backoff_s, "First retry wait, s")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  c->add_option("--backoff-max", o.max_backoff_s, "Longest retry wait, s")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  c->add_option("--timeout", o.io_timeout_s, "Seconds per socket read or write")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  c->add_option("--ingest-timeout",
                o.ingest_timeout_s,
                "Seconds to wait for the ingest (0: no limit)")
      ->check(CLI::Range(0.0, 1e7))
      ->capture_default_str();
  c->add_flag("--no-wait",
              a.no_wait,
              "Return once uploaded; do not wait for the ingest");
  c->add_option(
      "--ca-cert", o.ca_cert_file, "CA bundle (PEM) to trust for https");
  c->add_flag(
      "--insecure", a.insecure, "Do not verify the server's TLS certificate");
  c->add_flag("-q,--quiet", a.quiet, "No progress lines");
}

void RegisterUpload(CommandRegistry& registry) {
  auto a = std::make_shared<UploadArgs>();
  CLI::App* c = registry.Add(
      nullptr,
      "upload",
      "Upload a survey bundle to rfsurvey serve (resumable: survives dropped "
      "links and server restarts) and wait until it is ingested",
      [a]() -> int { return RunUpload(*a); });
  AddUploadOptions(c, *a);
}

}  // namespace

void RegisterServerCommands(CommandRegistry& registry) {
  RegisterServe(registry);
  RegisterTokens(registry);
  RegisterUpload(registry);
}

}  // namespace rfs::cli
