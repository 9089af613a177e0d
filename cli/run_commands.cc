// rfsurvey run, runs, variants and the fingerprint map commands: SLAM runs on
// a local data directory with the job code the server runs.
#include <fcntl.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>

#include "cli/app.h"
#include "cli/commands.h"
#include "core/time.h"
#include "fingerprint/map_builder.h"
#include "fingerprint/map_change.h"
#include "server/db_pool.h"
#include "server/fingerprints/fingerprint_job.h"
#include "server/fingerprints/fingerprint_service.h"
#include "server/fingerprints/map_codec.h"
#include "server/jobs/job_runner.h"
#include "server/runs/run_job.h"
#include "server/runs/survey_inputs.h"
#include "slam/variant.h"
#include "storage/data_dir.h"
#include "storage/fingerprint_store.h"
#include "storage/run_store.h"
#include "storage/survey_store.h"

namespace rfs::cli {
namespace {

// The lock `rfsurvey serve` holds: a local run next to a running server would
// race its job runner for the queue, so it is refused.
class ServeLock {
 public:
  ~ServeLock() {
    if (fd_ >= 0) ::close(fd_);
  }
  // Only an embedded database needs it: PostgreSQL's job claims are atomic
  // across processes.
  Status Take(const storage::StoreLocation& location) {
    if (!location.embedded_db()) return Status::Ok();
    const std::filesystem::path root = location.DatabaseDir();
    const auto path = root / "serve.lock";
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) {
      return IoError(std::string("cannot open: ") + std::strerror(errno),
                     path.string());
    }
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      return FailedPreconditionError(
          "a server is using " + root.string() +
          "; start the run there with POST /api/v1/runs, or stop it");
    }
    return Status::Ok();
  }

 private:
  int fd_ = -1;
};

StatusOr<nlohmann::json> ReadOptionsFile(const std::string& path) {
  if (path.empty()) return nlohmann::json::object();
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError("cannot open the options file", path);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return InvalidArgumentError("not a JSON object", path);
  }
  return j;
}

struct RunArgs {
  storage::StoreLocation data;
  std::string survey;
  std::string variant;
  std::string options_file;
  std::string options_json;
  int64_t seed = 0;
  bool quiet = false;
};

void PrintMetrics(const nlohmann::json& metrics) {
  for (const char* key : {"ate_map", "ate_building"}) {
    if (!metrics.contains(key) || !metrics[key].contains("rmse")) continue;
    const auto& a = metrics[key];
    std::fprintf(stderr,
                 "%s (%s): rmse %.3f m, median %.3f m, max %.3f m, final "
                 "heading error %.2f deg\n",
                 key,
                 a.value("alignment", "").c_str(),
                 a["rmse"].get<double>(),
                 a["median"].get<double>(),
                 a["max"].get<double>(),
                 a["final_heading_error_deg"].get<double>());
  }
  if (metrics.contains("rpe_1m")) {
    std::fprintf(stderr,
                 "rpe over 1 m: translation rmse %.3f m, rotation rmse %.2f "
                 "deg\n",
                 metrics["rpe_1m"]["translation_m"]["rmse"].get<double>(),
                 metrics["rpe_1m"]["rotation_deg"]["rmse"].get<double>());
  }
}

// Runs a queued job of `kinds` on this thread with the server's job code,
// printing its progress; Ctrl-C cancels it (the job sees its stop flag)
// instead of killing the process half-way through a write.
StatusOr<storage::JobRecord> RunJobHere(
    server::DbPool& pool,
    const server::jobs::JobKindRegistry& kinds,
    JobId job_id,
    bool quiet) {
  // The job runner logs through spdlog; the progress lines say enough here.
  spdlog::set_level(spdlog::level::warn);
  ProgressPrinter printer(quiet);
  server::jobs::RunnerOptions ro;
  ro.workers = 0;
  ro.instance_id = server::jobs::MakeInstanceId();
  ro.on_progress = [&printer](JobId, double f, const std::string& stage) {
    printer.Report(f, stage);
  };
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  server::jobs::JobRunner runner(pool, kinds, ro);
  if (auto started = runner.Start(); !started.ok()) return started.status();
  std::atomic<bool> finished{false};
  std::thread watcher([&] {
    const timespec tick{0, 200'000'000};
    while (!finished) {
      if (sigtimedwait(&stop_signals, nullptr, &tick) > 0) {
        std::fprintf(stderr, "stopping...\n");
        runner.Cancel(job_id);
      }
    }
  });
  auto job = runner.RunNow(job_id);
  finished = true;
  watcher.join();
  runner.Stop(std::chrono::seconds(5));
  return job;
}

int RunRun(const RunArgs& a) {
  const storage::StoreLocation& root = a.data;
  {
    auto dir = storage::DataDir::Open(root, /*create=*/false);
    if (!dir.ok()) return ReportError(dir.status());
  }
  ServeLock lock;
  if (Status s = lock.Take(root); !s.ok()) return ReportError(s);
  auto options = ReadOptionsFile(a.options_file);
  if (!options.ok()) return ReportError(options.status());
  if (!a.options_json.empty()) {
    nlohmann::json extra =
        nlohmann::json::parse(a.options_json, nullptr, false);
    if (extra.is_discarded() || !extra.is_object()) {
      return ReportError(
          InvalidArgumentError("not a JSON object", "--options-json"));
    }
    options->merge_patch(extra);
  }

  server::DbPool pool(root, storage::OpenOptions{}, 4);
  server::jobs::JobKindRegistry kinds;
  const slam::VariantCatalog& variants = slam::BuiltInVariants();
  if (Status s = server::runs::RegisterRunKinds(variants, pool, kinds);
      !s.ok()) {
    return ReportError(s);
  }
  const slam::Variant* variant = variants.Find(a.variant);
  if (variant == nullptr) {
    std::string names;
    for (const slam::Variant* v : variants.All()) names += " " + v->name;
    return ReportError(InvalidArgumentError(
        "no variant '" + a.variant + "'; this build has:" + names,
        "--variant"));
  }
  auto effective = server::runs::EffectiveOptions(*variant, *options);
  if (!effective.ok()) {
    return ReportError(effective.status().WithContext("options"));
  }
  StatusOr<server::runs::EnqueuedRun> queued = InternalError("not run");
  {
    auto lease = pool.Acquire();
    if (!lease.ok()) return ReportError(lease.status());
    queued = server::runs::EnqueueRun(lease->db(),
                                      *variant,
                                      SurveyId(a.survey),
                                      *effective,
                                      a.seed,
                                      std::nullopt,
                                      Now());
  }
  if (!queued.ok()) return ReportError(queued.status());
  if (!a.quiet) {
    std::fprintf(stderr,
                 "run %lld of survey %s: variant %s, seed %lld\n",
                 static_cast<long long>(queued->run.value()),
                 a.survey.c_str(),
                 a.variant.c_str(),
                 static_cast<long long>(a.seed));
  }

  auto job = RunJobHere(pool, kinds, queued->job, a.quiet);
  if (!job.ok()) return ReportError(job.status());
  if (job->state != storage::JobState::kDone) {
    const nlohmann::json err =
        nlohmann::json::parse(job->error_json, nullptr, false);
    const std::string message =
        !err.is_discarded() && err.contains("message")
            ? err["message"].get<std::string>()
            : std::string(storage::JobStateName(job->state));
    return ReportError(job->state == storage::JobState::kCancelled
                           ? CancelledError("the run was cancelled")
                           : FailedPreconditionError(
                                 "run " + std::to_string(queued->run.value()) +
                                 " failed: " + message));
  }
  const nlohmann::json result =
      nlohmann::json::parse(job->result_json, nullptr, false);
  if (!a.quiet && !result.is_discarded() && result.contains("metrics")) {
    PrintMetrics(result["metrics"]);
  }
  std::printf("%lld\n", static_cast<long long>(queued->run.value()));
  return kExitOk;
}

// The variants this build has: with --json the API's /variants document,
// else one block per variant with its input streams and option table.
int RunVariants(bool json) {
  const slam::VariantCatalog& catalog = slam::BuiltInVariants();
  nlohmann::json all = nlohmann::json::array();
  for (const slam::Variant* v : catalog.All()) {
    all.push_back(server::runs::VariantJson(*v));
  }
  if (json) {
    std::printf("%s\n", nlohmann::json{{"variants", all}}.dump(1).c_str());
    return kExitOk;
  }
  for (const nlohmann::json& v : all) {
    std::printf("%s: %s\n  reads: %s\n",
                v["name"].get<std::string>().c_str(),
                v["description"].get<std::string>().c_str(),
                v["inputs"].dump().c_str());
    for (const nlohmann::json& o : v["options"]) {
      std::string range;
      if (o.contains("min")) range += " [" + o["min"].dump() + ", ";
      if (o.contains("max")) range += o["max"].dump() + "]";
      if (o.contains("choices")) range += " " + o["choices"].dump();
      if (o.contains("input_default")) range += " (-1: the scan source's)";
      std::printf("  %-36s %-8s %-6s default %s%s\n",
                  o["name"].get<std::string>().c_str(),
                  o["type"].get<std::string>().c_str(),
                  o.value("unit", std::string("")).c_str(),
                  o["default"].dump().c_str(),
                  range.c_str());
    }
  }
  return kExitOk;
}

struct RunsArgs {
  storage::StoreLocation data;
  std::string survey;
  bool json = false;
};

// One JSON object per line: everything stored of a run but its artifacts, for
// scripts and for comparing runs across builds.
nlohmann::json RunAsJson(const storage::RunRecord& r) {
  auto parsed = [](const std::string& text) {
    nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    return j.is_discarded() ? nlohmann::json::object() : j;
  };
  nlohmann::json j = {{"run", r.id.value()},
                      {"survey", r.survey_id.value()},
                      {"variant", r.variant},
                      {"state", std::string(storage::JobStateName(r.state))},
                      {"seed", r.seed},
                      {"spec", parsed(r.spec_json)},
                      {"code_version", r.code_version},
                      {"summary", parsed(r.summary_json)},
                      {"metrics", parsed(r.metrics_json)}};
  if (r.source_run) j["source_run"] = r.source_run->value();
  return j;
}

void PrintRunRow(const storage::RunRecord& r) {
  const nlohmann::json m =
      nlohmann::json::parse(r.metrics_json, nullptr, false);
  auto rmse = [&](const char* key) {
    if (m.is_discarded() || !m.contains(key) || !m[key].contains("rmse")) {
      return std::string("-");
    }
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3f", m[key]["rmse"].get<double>());
    return std::string(buf);
  };
  std::printf("%-6lld %-24s %-22s %-10s %6lld %12s %12s\n",
              static_cast<long long>(r.id.value()),
              r.survey_id.value().c_str(),
              r.variant.c_str(),
              std::string(storage::JobStateName(r.state)).c_str(),
              static_cast<long long>(r.seed),
              rmse("ate_map").c_str(),
              rmse("ate_building").c_str());
}

int RunRuns(const RunsArgs& a) {
  auto dir = storage::DataDir::Open(a.data, /*create=*/false);
  if (!dir.ok()) return ReportError(dir.status());
  storage::RunStore store(dir->db());
  std::vector<SurveyId> surveys;
  if (!a.survey.empty()) {
    surveys.push_back(SurveyId(a.survey));
  } else {
    auto all = storage::SurveyStore(dir->db()).List(100000, 0);
    if (!all.ok()) return ReportError(all.status());
    for (const auto& s : *all) surveys.push_back(s.id);
  }
  if (!a.json) {
    std::printf("%-6s %-24s %-22s %-10s %6s %12s %12s\n",
                "run",
                "survey",
                "variant",
                "state",
                "seed",
                "ate_map_m",
                "ate_bldg_m");
  }
  for (const SurveyId& id : surveys) {
    auto runs = store.ListBySurvey(id, 100000, 0);
    if (!runs.ok()) return ReportError(runs.status());
    for (const auto& r : *runs) {
      if (a.json) {
        std::printf("%s\n", RunAsJson(r).dump().c_str());
      } else {
        PrintRunRow(r);
      }
    }
  }
  return kExitOk;
}

struct FingerprintBuildArgs {
  storage::StoreLocation data;
  int64_t run = 0;
  std::string name;
  std::string options_json;
  bool quiet = false;
};

struct FingerprintCombineArgs {
  std::vector<int64_t> maps;
  storage::StoreLocation data;
  std::string name;
  std::string weighting = "chosen";
};

// rfsurvey fingerprint combine: the server's combination, here.
int RunFingerprintCombine(const FingerprintCombineArgs& a) {
  if (a.maps.size() < 2) {
    return ReportError(InvalidArgumentError("give 2 or more map ids", "MAPS"));
  }
  fingerprint::CombineOptions o;
  if (a.weighting == "chosen") {
    o.weighting = fingerprint::CombineWeighting::kChosen;
    o.weights.assign(a.maps.size(), 1.0);
  } else if (a.weighting == "age") {
    o.weighting = fingerprint::CombineWeighting::kAge;
  } else {
    return ReportError(
        InvalidArgumentError("must be chosen or age", "--weighting"));
  }
  const storage::StoreLocation& root = a.data;
  ServeLock lock;
  if (Status s = lock.Take(root); !s.ok()) return ReportError(s);
  auto dir = storage::DataDir::Open(root, /*create=*/false);
  if (!dir.ok()) return ReportError(dir.status());
  storage::FingerprintStore store(dir->db());
  std::vector<server::fingerprints::StoredMap> inputs;
  for (size_t i = 0; i < a.maps.size(); ++i) {
    const std::string at = "MAPS[" + std::to_string(i) + "]";
    auto record = store.Find(a.maps[i]);
    if (!record.ok()) return ReportError(record.status());
    auto cbor = store.LoadCbor(a.maps[i]);
    if (!cbor.ok()) return ReportError(cbor.status());
    if (!*record || !*cbor) {
      return ReportError(NotFoundError(
          "no built fingerprint map " + std::to_string(a.maps[i]), at));
    }
    auto map = server::fingerprints::DecodeMap(**cbor);
    if (!map.ok()) return ReportError(map.status().WithContext(at));
    inputs.push_back({**record, std::move(*map)});
  }
  auto id = server::fingerprints::CombineStoredMaps(
      dir->db(),
      inputs,
      o,
      a.name.empty() ? std::nullopt : std::optional<std::string>(a.name),
      Now());
  if (!id.ok()) return ReportError(id.status());
  std::printf("%lld\n", static_cast<long long>(*id));
  return kExitOk;
}

// rfsurvey fingerprint build: the server's fingerprint-map job, here.
int RunFingerprintBuild(const FingerprintBuildArgs& a) {
  const storage::StoreLocation& root = a.data;
  {
    auto dir = storage::DataDir::Open(root, /*create=*/false);
    if (!dir.ok()) return ReportError(dir.status());
  }
  ServeLock lock;
  if (Status s = lock.Take(root); !s.ok()) return ReportError(s);
  nlohmann::json options = nlohmann::json::object();
  if (!a.options_json.empty()) {
    options = nlohmann::json::parse(a.options_json, nullptr, false);
    if (options.is_discarded() || !options.is_object()) {
      return ReportError(
          InvalidArgumentError("not a JSON object", "--options-json"));
    }
  }
  server::DbPool pool(root, storage::OpenOptions{}, 4);
  auto service =
      std::make_shared<server::fingerprints::FingerprintService>(pool);
  server::jobs::JobKindRegistry kinds;
  if (Status s = server::fingerprints::RegisterFingerprintJobKind(
          pool, service, kinds);
      !s.ok()) {
    return ReportError(s);
  }
  StatusOr<server::fingerprints::EnqueuedMap> queued = InternalError("");
  {
    auto lease = pool.Acquire();
    if (!lease.ok()) return ReportError(lease.status());
    queued = server::fingerprints::EnqueueFingerprintMap(
        lease->db(), RunId(a.run), a.name, options, std::nullopt, Now());
  }
  if (!queued.ok()) {
    const Status& s = queued.status();
    return ReportError(s.code() == StatusCode::kInvalidArgument &&
                               !s.context().empty()
                           ? s.WithContext("options")
                           : s);
  }
  auto job = RunJobHere(pool, kinds, queued->job, a.quiet);
  if (!job.ok()) return ReportError(job.status());
  if (job->state != storage::JobState::kDone) {
    const nlohmann::json err =
        nlohmann::json::parse(job->error_json, nullptr, false);
    return ReportError(FailedPreconditionError(
        "fingerprint map " + std::to_string(queued->map_id) + " failed: " +
        (!err.is_discarded() && err.contains("message")
             ? err["message"].get<std::string>()
             : std::string(storage::JobStateName(job->state)))));
  }
  const nlohmann::json result =
      nlohmann::json::parse(job->result_json, nullptr, false);
  if (!a.quiet && !result.is_discarded()) {
    std::fprintf(stderr,
                 "%lld sites, %lld access points from %lld of %lld scans "
                 "(%lld outside the trajectory, %lld in its gaps), %.1f m of "
                 "path\n",
                 result.value("sites", 0LL),
                 result.value("access_points", 0LL),
                 result.value("scans_used", 0LL),
                 result.value("scans", 0LL),
                 result.value("scans_outside_trajectory", 0LL),
                 result.value("scans_in_trajectory_gaps", 0LL),
                 result.value("path_length_m", 0.0));
  }
  std::printf("%lld\n", static_cast<long long>(queued->map_id));
  return kExitOk;
}

int RunFingerprintList(const storage::StoreLocation& data) {
  auto dir = storage::DataDir::Open(data, /*create=*/false);
  if (!dir.ok()) return ReportError(dir.status());
  auto maps = storage::FingerprintStore(dir->db()).List();
  if (!maps.ok()) return ReportError(maps.status());
  std::printf("%-5s %-24s %-10s %6s %-9s %6s %5s  %s\n",
              "map",
              "survey",
              "state",
              "run",
              "frame",
              "sites",
              "aps",
              "name");
  for (const auto& m : *maps) {
    std::printf("%-5lld %-24s %-10s %6s %-9s %6lld %5lld  %s\n",
                static_cast<long long>(m.id),
                m.survey_id.value().c_str(),
                std::string(storage::JobStateName(m.state)).c_str(),
                m.run ? std::to_string(m.run->value()).c_str() : "-",
                m.frame.c_str(),
                static_cast<long long>(m.site_count),
                static_cast<long long>(m.ap_count),
                m.name.c_str());
  }
  return kExitOk;
}

struct FingerprintExportArgs {
  storage::StoreLocation data;
  int64_t map = 0;
  std::string output;
  std::string format = "json";
};

int RunFingerprintExport(const FingerprintExportArgs& a) {
  if (a.format != "json" && a.format != "cbor") {
    return ReportError(
        InvalidArgumentError("must be json or cbor", "--format"));
  }
  auto dir = storage::DataDir::Open(a.data, /*create=*/false);
  if (!dir.ok()) return ReportError(dir.status());
  auto cbor = storage::FingerprintStore(dir->db()).LoadCbor(a.map);
  if (!cbor.ok()) return ReportError(cbor.status());
  if (!*cbor) {
    return ReportError(FailedPreconditionError(
        "fingerprint map " + std::to_string(a.map) + " is not built yet"));
  }
  auto map = server::fingerprints::DecodeMap(**cbor);
  if (!map.ok()) return ReportError(map.status().WithContext("stored map"));
  const std::string bytes =
      a.format == "cbor" ? **cbor : server::fingerprints::EncodeMapJson(*map);
  std::ofstream out(a.output, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) return ReportError(IoError("cannot write", a.output));
  std::fprintf(stderr,
               "wrote %s (%zu sites, %zu access points)\n",
               a.output.c_str(),
               map->sites.size(),
               map->access_points.size());
  return kExitOk;
}

// `run` and `runs`.
void RegisterRunAndRuns(CommandRegistry& registry) {
  auto run = std::make_shared<RunArgs>();
  CLI::App* c = registry.Add(
      nullptr,
      "run",
      "Run a SLAM variant on a stored survey (locally, with the server's job "
      "code); prints the new run's id",
      [run] { return RunRun(*run); });
  AddStoreFlags(c, run->data);
  c->add_option("--survey", run->survey, "Survey id")->required();
  c->add_option("--variant",
                run->variant,
                "Pipeline variant (odometry, odometry+bearing, ...)")
      ->required();
  c->add_option(
      "--options", run->options_file, "JSON file with the variant's options");
  c->add_option("--options-json",
                run->options_json,
                "Options as a JSON object (merged over --options)");
  c->add_option("--seed", run->seed, "Seed (same inputs + seed = same run)")
      ->check(CLI::NonNegativeNumber);
  c->add_flag("--quiet", run->quiet, "No progress lines");

  auto variants_json = std::make_shared<bool>(false);
  c = registry.Add(nullptr,
                   "variants",
                   "List this build's SLAM variants with the streams they "
                   "read and their options (type, unit, default, range)",
                   [variants_json] { return RunVariants(*variants_json); });
  c->add_flag("--json", *variants_json, "As GET /api/v1/variants answers");

  auto runs = std::make_shared<RunsArgs>();
  c = registry.Add(
      nullptr, "runs", "List the stored runs with their ATE", [runs] {
        return RunRuns(*runs);
      });
  AddStoreFlags(c, runs->data);
  c->add_option("--survey", runs->survey, "Only this survey's runs");
  c->add_flag("--json",
              runs->json,
              "One JSON object per run and line (spec, summary, metrics)");
}

// `fingerprint build|combine|list|export`.
void RegisterFingerprintMapCommands(CommandRegistry& registry) {
  CLI::App* fp = registry.FindGroup("fingerprint");
  if (fp == nullptr) {
    fp = registry.AddGroup("fingerprint", "WiFi fingerprint maps");
  }
  auto build = std::make_shared<FingerprintBuildArgs>();
  CLI::App* c =
      registry.Add(fp,
                   "build",
                   "Build a fingerprint map from a finished run's trajectory "
                   "and its survey's WiFi scans (the server's fingerprint-map "
                   "job, locally); prints the map's id",
                   [build] { return RunFingerprintBuild(*build); });
  AddStoreFlags(c, build->data);
  c->add_option("--run", build->run, "Run id")->required();
  c->add_option("--name", build->name, "Map name (default: variant and run)");
  c->add_option("--options-json",
                build->options_json,
                "Build options as JSON (docs/api.md: site_spacing_m, "
                "window_s, ...)");
  c->add_flag("--quiet", build->quiet, "No progress lines");
  auto combine = std::make_shared<FingerprintCombineArgs>();
  c = registry.Add(fp,
                   "combine",
                   "Combine built maps into one (the surveys of one floor, "
                   "or every floor's of a campus: each site keeps its "
                   "building and floor); prints the new map's id",
                   [combine] { return RunFingerprintCombine(*combine); });
  c->add_option("MAPS", combine->maps, "Map ids (2 or more)")->required();
  AddStoreFlags(c, combine->data);
  c->add_option("--name", combine->name, "Map name");
  c->add_option("--weighting",
                combine->weighting,
                "chosen (every map weighs 1) or age (newer surveys weigh "
                "more)")
      ->capture_default_str();
  auto list = std::make_shared<storage::StoreLocation>();
  c = registry.Add(fp, "list", "List the fingerprint maps", [list] {
    return RunFingerprintList(*list);
  });
  AddStoreFlags(c, *list);
  auto fexport = std::make_shared<FingerprintExportArgs>();
  c = registry.Add(fp,
                   "export",
                   "Write a fingerprint map to a file (for eval locate --map)",
                   [fexport] { return RunFingerprintExport(*fexport); });
  c->add_option("MAP", fexport->map, "Map id")->required();
  AddStoreFlags(c, fexport->data);
  c->add_option("-o,--output", fexport->output, "Output file")->required();
  c->add_option("--format", fexport->format, "json or cbor")
      ->capture_default_str();
}

}  // namespace

void RegisterRunCommands(CommandRegistry& registry) {
  RegisterRunAndRuns(registry);
  RegisterExportCommands(registry);
  RegisterFingerprintMapCommands(registry);
}

}  // namespace rfs::cli
