// rfsurvey run, runs, export: SLAM runs on a local data directory, with the
// job code the server runs, and their trajectories as files.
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
#include "server/runs/export.h"
#include "server/runs/geojson.h"
#include "server/runs/run_job.h"
#include "server/runs/survey_inputs.h"
#include "slam/pose_graph/graph_io.h"
#include "slam/pose_graph/qr_registration.h"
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
  Status Take(const std::filesystem::path& root) {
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
  std::string data;
  std::string survey;
  std::string variant;
  std::string options_file;
  std::string options_json;
  int64_t seed = 0;
  bool quiet = false;
};

// Progress lines on stderr: one per stage change or 5% step.
class ProgressPrinter {
 public:
  explicit ProgressPrinter(bool quiet) : quiet_(quiet) {}
  void Report(double f, const std::string& stage) {
    if (quiet_) return;
    std::lock_guard lock(mu_);
    const int pct = static_cast<int>(std::floor(f * 100));
    if (stage == stage_ && pct < last_pct_ + 5) return;
    last_pct_ = pct;
    stage_ = stage;
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_)
            .count();
    std::fprintf(stderr, "[%3d%%] %6.1fs %s\n", pct, s, stage.c_str());
  }

 private:
  const bool quiet_;
  std::mutex mu_;
  int last_pct_ = -100;
  std::string stage_;
  const std::chrono::steady_clock::time_point start_ =
      std::chrono::steady_clock::now();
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
  const std::filesystem::path root(a.data);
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
  std::string data;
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

Status WriteText(const std::string& path, const std::string& text) {
  if (path == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
    return Status::Ok();
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return IoError("cannot open for writing", path);
  out << text;
  out.close();
  if (!out) return IoError("write failed", path);
  return Status::Ok();
}

struct ExportArgs {
  std::string what;  // A run id or a survey id.
  std::string data;
  std::string format = "tum";
  std::string frame = "map";
  std::string output = "-";
};

// A run id from the command line, or kInvalidArgument naming `what`.
StatusOr<RunId> ParseRunId(const std::string& text, const char* what) {
  char* end = nullptr;
  const long long id = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || id <= 0) {
    return InvalidArgumentError(
        "'" + text + "' is not a run id (see rfsurvey runs)", what);
  }
  return RunId(id);
}

StatusOr<storage::RunRecord> FindRun(storage::RunStore& store,
                                     RunId id,
                                     const std::string& data) {
  RFS_ASSIGN_OR_RETURN(auto run, store.Find(id));
  if (!run) {
    return NotFoundError("no run " + std::to_string(id.value()) + " in " +
                         data);
  }
  return *run;
}

int RunExportTrajectory(const ExportArgs& a) {
  auto format = server::runs::ParseTrajectoryFormat(a.format);
  if (!format.ok()) return ReportError(format.status().WithContext("--format"));
  auto frame = storage::ParsePoseFrame(a.frame);
  if (!frame.ok()) return ReportError(frame.status().WithContext("--frame"));
  auto parsed = ParseRunId(a.what, "RUN");
  if (!parsed.ok()) return ReportError(parsed.status());
  const int64_t id = parsed->value();
  auto dir = storage::DataDir::Open(a.data, /*create=*/false);
  if (!dir.ok()) return ReportError(dir.status());
  storage::RunStore store(dir->db());
  auto run = FindRun(store, RunId(id), a.data);
  if (!run.ok()) return ReportError(run.status());
  auto poses = store.Poses(RunId(id), *frame);
  if (!poses.ok()) return ReportError(poses.status());
  if (poses->empty()) {
    return ReportError(
        NotFoundError("run " + a.what + " (" +
                      std::string(storage::JobStateName(run->state)) +
                      ") has no trajectory in the " + a.frame + " frame"));
  }
  const std::string text = server::runs::FormatTrajectory(
      *poses,
      *format,
      {"rfsurvey run " + a.what + ", variant " + run->variant + ", survey " +
           run->survey_id.value() + ", seed " + std::to_string(run->seed),
       "frame: " + a.frame + " (" + a.frame + "_T_base)"});
  if (Status s = WriteText(a.output, text); !s.ok()) return ReportError(s);
  if (a.output != "-") {
    std::fprintf(
        stderr, "wrote %zu poses to %s\n", poses->size(), a.output.c_str());
  }
  return kExitOk;
}

int RunExportGroundTruth(const ExportArgs& a) {
  auto format = server::runs::ParseTrajectoryFormat(a.format);
  if (!format.ok()) return ReportError(format.status().WithContext("--format"));
  auto dir = storage::DataDir::Open(a.data, /*create=*/false);
  if (!dir.ok()) return ReportError(dir.status());
  auto inputs = server::runs::LoadSurveyInputs(dir->db(), SurveyId(a.what));
  if (!inputs.ok()) return ReportError(inputs.status());
  std::vector<storage::RunPose> poses;
  std::string frame;
  std::string what;
  if (!inputs->ground_truth.empty()) {
    poses = server::runs::GroundTruthPoses(inputs->ground_truth);
    frame = inputs->manifest.groundtruth ? inputs->manifest.groundtruth->frame
                                         : std::string("building");
    what = "ground truth";
  } else if (!inputs->odometry_poses.empty()) {
    // Logs without ground truth carry the robot's own reference poses.
    for (const auto& p : inputs->odometry_poses) {
      if (!poses.empty() && p.t <= poses.back().t) continue;
      poses.push_back({p.t, Rigid3d::FromRigid2(p.odom_T_base), "odometry"});
    }
    frame = "odom";
    what = "reference odometry poses (the survey has no ground truth)";
  } else {
    return ReportError(NotFoundError("survey '" + a.what +
                                     "' has no ground truth or reference "
                                     "poses"));
  }
  const std::string text = server::runs::FormatTrajectory(
      poses, *format, {what + " of survey " + a.what, "frame: " + frame});
  if (Status s = WriteText(a.output, text); !s.ok()) return ReportError(s);
  if (a.output != "-") {
    std::fprintf(
        stderr, "wrote %zu poses to %s\n", poses.size(), a.output.c_str());
  }
  return kExitOk;
}

struct FingerprintBuildArgs {
  std::string data;
  int64_t run = 0;
  std::string name;
  std::string options_json;
  bool quiet = false;
};

struct FingerprintCombineArgs {
  std::vector<int64_t> maps;
  std::string data;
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
  const std::filesystem::path root(a.data);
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
  const std::filesystem::path root(a.data);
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

int RunFingerprintList(const std::string& data) {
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

int RunExportGraph(const ExportArgs& a) {
  auto id = ParseRunId(a.what, "RUN");
  if (!id.ok()) return ReportError(id.status());
  auto dir = storage::DataDir::Open(a.data, /*create=*/false);
  if (!dir.ok()) return ReportError(dir.status());
  storage::RunStore store(dir->db());
  auto run = FindRun(store, *id, a.data);
  if (!run.ok()) return ReportError(run.status());
  // A +qr run stored the graph it optimised; any other run's graph is its
  // trajectory's keyframes with the motion between them as edges.
  auto stored = store.FindArtifact(*id, "graph.g2o");
  if (!stored.ok()) return ReportError(stored.status());
  std::string text;
  std::string what;
  if (stored->has_value()) {
    text = (*stored)->bytes;
    what = "the optimised pose graph of run " + a.what;
  } else {
    auto poses = store.Poses(*id, storage::PoseFrame::kMap);
    if (!poses.ok()) return ReportError(poses.status());
    if (poses->size() < 2) {
      return ReportError(FailedPreconditionError(
          "run " + a.what + " (" +
          std::string(storage::JobStateName(run->state)) +
          ") has no trajectory to build a pose graph from"));
    }
    std::vector<OdometryPose> map_T_base;
    for (const storage::RunPose& p : *poses) {
      map_T_base.push_back({p.t, p.frame_T_base.ToRigid2()});
    }
    auto graph = slam::BuildRunPoseGraph(map_T_base, {});
    if (!graph.ok()) return ReportError(graph.status());
    auto formatted =
        slam::FormatPoseGraph(graph->graph, slam::PoseGraphFormat::kG2o);
    if (!formatted.ok()) return ReportError(formatted.status());
    text = "# rfsurvey run " + a.what + ", variant " + run->variant +
           ": keyframes of its map-frame trajectory, odometry edges\n" +
           *formatted;
    what = "the keyframe graph of run " + a.what;
  }
  if (Status s = WriteText(a.output, text); !s.ok()) return ReportError(s);
  if (a.output != "-") {
    std::fprintf(stderr, "wrote %s to %s\n", what.c_str(), a.output.c_str());
  }
  return kExitOk;
}

struct FingerprintExportArgs {
  std::string data;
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

struct GeoJsonArgs {
  std::string run;
  std::string survey;
  std::string data;
  std::string output = "-";
};

int RunExportGeoJson(const GeoJsonArgs& a) {
  if (a.run.empty() == a.survey.empty()) {
    return ReportError(
        InvalidArgumentError("give a run id or --survey, not both"));
  }
  auto dir = storage::DataDir::Open(a.data, /*create=*/false);
  if (!dir.ok()) return ReportError(dir.status());
  storage::RunStore store(dir->db());
  std::vector<storage::RunRecord> runs;
  SurveyId survey(a.survey);
  if (!a.run.empty()) {
    auto id = ParseRunId(a.run, "RUN");
    if (!id.ok()) return ReportError(id.status());
    auto run = FindRun(store, *id, a.data);
    if (!run.ok()) return ReportError(run.status());
    survey = run->survey_id;
    runs.push_back(*run);
  } else {
    auto all = store.ListBySurvey(survey, 100000, 0);
    if (!all.ok()) return ReportError(all.status());
    runs = *all;
  }
  auto inputs = server::runs::LoadSurveyInputs(dir->db(), survey);
  if (!inputs.ok()) return ReportError(inputs.status());
  if (!inputs->manifest.georeference) {
    return ReportError(FailedPreconditionError(
        "survey '" + survey.value() +
        "' has no georeference in its manifest (the building frame's "
        "latitude, longitude, height and heading): GeoJSON needs WGS84"));
  }
  server::runs::GeoJsonContent content;
  content.landmarks = inputs->landmarks;
  for (const storage::RunRecord& r : runs) {
    auto poses = store.Poses(r.id, storage::PoseFrame::kBuilding);
    if (!poses.ok()) return ReportError(poses.status());
    if (poses->empty()) {
      if (!a.run.empty()) {
        return ReportError(FailedPreconditionError(
            "run " + a.run + " (" + r.variant +
            ") has no building-frame trajectory; register it with a +qr "
            "variant (rfsurvey run --variant " +
            r.variant + "+qr --options-json '{\"source_run\": " + a.run +
            "}')"));
      }
      continue;
    }
    content.tracks.push_back(
        {"run " + std::to_string(r.id.value()) + " (" + r.variant + ")",
         {{"run_id", r.id.value()}, {"variant", r.variant}},
         std::move(*poses)});
  }
  if (a.run.empty() && !inputs->ground_truth.empty() &&
      (!inputs->manifest.groundtruth ||
       inputs->manifest.groundtruth->frame == "building")) {
    content.tracks.push_back(
        {"ground truth",
         {{"ground_truth", true}},
         server::runs::GroundTruthPoses(inputs->ground_truth)});
  }
  // Fingerprint sites along the newest registered run (the server keeps no
  // fingerprint maps of its own yet): every 2 m, from the survey's scans.
  for (auto it = content.tracks.rbegin(); it != content.tracks.rend(); ++it) {
    if (!it->properties.contains("run_id") || inputs->wifi.empty()) continue;
    std::vector<fingerprint::StampedPose2d> trajectory;
    for (const storage::RunPose& p : it->building_T_base) {
      trajectory.push_back({p.t, p.frame_T_base.ToRigid2()});
    }
    auto map = fingerprint::BuildFingerprintMap(trajectory, inputs->wifi);
    if (map.ok()) {
      content.sites = std::move(map->map.sites);
      content.sites_from = it->name;
    } else {
      std::fprintf(stderr,
                   "no fingerprint sites: %s\n",
                   map.status().ToString().c_str());
    }
    break;
  }
  auto text =
      server::runs::FormatGeoJson(*inputs->manifest.georeference, content);
  if (!text.ok()) return ReportError(text.status());
  if (Status s = WriteText(a.output, *text); !s.ok()) return ReportError(s);
  if (a.output != "-") {
    std::fprintf(stderr,
                 "wrote %zu trajectories, %zu landmarks and %zu fingerprint "
                 "sites to %s\n",
                 content.tracks.size(),
                 content.landmarks.size(),
                 content.sites.size(),
                 a.output.c_str());
  }
  return kExitOk;
}

// The fused model of an rgbd run, as stored with it.
int RunExportCloud(const ExportArgs& a) {
  auto parsed = ParseRunId(a.what, "RUN");
  if (!parsed.ok()) return ReportError(parsed.status());
  const int64_t id = parsed->value();
  auto dir = storage::DataDir::Open(a.data, /*create=*/false);
  if (!dir.ok()) return ReportError(dir.status());
  storage::RunStore store(dir->db());
  auto run = FindRun(store, RunId(id), a.data);
  if (!run.ok()) return ReportError(run.status());
  const std::string name(slam::kRgbdModelArtifact);
  auto artifact = store.FindArtifact(RunId(id), name);
  if (!artifact.ok()) return ReportError(artifact.status());
  if (!artifact->has_value()) {
    return ReportError(
        NotFoundError("run " + a.what + " (variant " + run->variant + ", " +
                      std::string(storage::JobStateName(run->state)) +
                      ") has no " + name + "; the rgbd variant makes one"));
  }
  if (Status s = WriteText(a.output, (*artifact)->bytes); !s.ok()) {
    return ReportError(s);
  }
  if (a.output != "-") {
    std::fprintf(stderr,
                 "wrote %zu bytes to %s\n",
                 (*artifact)->bytes.size(),
                 a.output.c_str());
  }
  return kExitOk;
}

// A run's occupancy grid as a nav2 map_server map: the YAML at -o and the
// PGM beside it (same stem), its `image:` field naming that PGM.
int RunExportMap(const ExportArgs& a) {
  auto parsed = ParseRunId(a.what, "RUN");
  if (!parsed.ok()) return ReportError(parsed.status());
  const int64_t id = parsed->value();
  const std::filesystem::path yaml_path(a.output);
  if (a.output.empty() || a.output == "-" || yaml_path.extension() != ".yaml") {
    return ReportError(
        InvalidArgumentError("give the YAML file to write (floor.yaml); the "
                             "PGM goes next to it",
                             "-o"));
  }
  auto dir = storage::DataDir::Open(a.data, /*create=*/false);
  if (!dir.ok()) return ReportError(dir.status());
  storage::RunStore store(dir->db());
  auto run = FindRun(store, RunId(id), a.data);
  if (!run.ok()) return ReportError(run.status());
  auto pgm = store.FindArtifact(RunId(id), "occupancy.pgm");
  if (!pgm.ok()) return ReportError(pgm.status());
  auto yaml = store.FindArtifact(RunId(id), "occupancy.yaml");
  if (!yaml.ok()) return ReportError(yaml.status());
  if (!pgm->has_value() || !yaml->has_value()) {
    return ReportError(
        NotFoundError("run " + a.what + " (" + run->variant + ", " +
                      std::string(storage::JobStateName(run->state)) +
                      ") has no occupancy grid (variants with a map: dpslam)"));
  }
  std::filesystem::path pgm_path = yaml_path;
  pgm_path.replace_extension(".pgm");
  std::string text;
  std::istringstream lines((*yaml)->bytes);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.rfind("image:", 0) == 0) {
      line = "image: " + pgm_path.filename().string();
    }
    text += line + "\n";
  }
  if (Status s = WriteText(pgm_path.string(), (*pgm)->bytes); !s.ok()) {
    return ReportError(s);
  }
  if (Status s = WriteText(yaml_path.string(), text); !s.ok()) {
    return ReportError(s);
  }
  std::fprintf(
      stderr, "wrote %s and %s\n", yaml_path.c_str(), pgm_path.c_str());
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
  c->add_option("--data", run->data, "Data directory")->required();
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
  c->add_option("--data", runs->data, "Data directory")->required();
  c->add_option("--survey", runs->survey, "Only this survey's runs");
  c->add_flag("--json",
              runs->json,
              "One JSON object per run and line (spec, summary, metrics)");
}

// `export trajectory|cloud|groundtruth`.
void RegisterPoseExports(CommandRegistry& registry, CLI::App* group) {
  auto traj = std::make_shared<ExportArgs>();
  CLI::App* c = registry.Add(
      group, "trajectory", "A run's trajectory (TUM or CSV)", [traj] {
        return RunExportTrajectory(*traj);
      });
  c->add_option("RUN", traj->what, "Run id")->required();
  c->add_option("--data", traj->data, "Data directory")->required();
  c->add_option("--format", traj->format, "tum or csv")->capture_default_str();
  c->add_option("--frame", traj->frame, "map or building")
      ->capture_default_str();
  c->add_option("-o,--output", traj->output, "Output file ('-': stdout)")
      ->capture_default_str();
  auto cloud = std::make_shared<ExportArgs>();
  c = registry.Add(group,
                   "cloud",
                   "An rgbd run's fused coloured point cloud (binary PLY)",
                   [cloud] { return RunExportCloud(*cloud); });
  c->add_option("RUN", cloud->what, "Run id")->required();
  c->add_option("--data", cloud->data, "Data directory")->required();
  c->add_option("-o,--output", cloud->output, "Output file ('-': stdout)")
      ->required();
  auto gt = std::make_shared<ExportArgs>();
  c = registry.Add(group,
                   "groundtruth",
                   "A survey's ground truth or reference poses (TUM or CSV)",
                   [gt] { return RunExportGroundTruth(*gt); });
  c->add_option("SURVEY", gt->what, "Survey id")->required();
  c->add_option("--data", gt->data, "Data directory")->required();
  c->add_option("--format", gt->format, "tum or csv")->capture_default_str();
  c->add_option("-o,--output", gt->output, "Output file ('-': stdout)")
      ->capture_default_str();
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
  c->add_option("--data", build->data, "Data directory")->required();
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
  c->add_option("--data", combine->data, "Data directory")->required();
  c->add_option("--name", combine->name, "Map name");
  c->add_option("--weighting",
                combine->weighting,
                "chosen (every map weighs 1) or age (newer surveys weigh "
                "more)")
      ->capture_default_str();
  auto list = std::make_shared<std::string>();
  c = registry.Add(fp, "list", "List the fingerprint maps", [list] {
    return RunFingerprintList(*list);
  });
  c->add_option("--data", *list, "Data directory")->required();
  auto fexport = std::make_shared<FingerprintExportArgs>();
  c = registry.Add(fp,
                   "export",
                   "Write a fingerprint map to a file (for eval locate --map)",
                   [fexport] { return RunFingerprintExport(*fexport); });
  c->add_option("MAP", fexport->map, "Map id")->required();
  c->add_option("--data", fexport->data, "Data directory")->required();
  c->add_option("-o,--output", fexport->output, "Output file")->required();
  c->add_option("--format", fexport->format, "json or cbor")
      ->capture_default_str();
}

// `export graph|geojson|map`.
void RegisterMapExports(CommandRegistry& registry, CLI::App* group) {
  auto graph = std::make_shared<ExportArgs>();
  CLI::App* c =
      registry.Add(group,
                   "graph",
                   "A run's pose graph as g2o (a +qr run's optimised graph; "
                   "otherwise its trajectory's keyframes and odometry edges)",
                   [graph] { return RunExportGraph(*graph); });
  c->add_option("RUN", graph->what, "Run id")->required();
  c->add_option("--data", graph->data, "Data directory")->required();
  c->add_option("-o,--output", graph->output, "Output file ('-': stdout)")
      ->capture_default_str();
  auto geo = std::make_shared<GeoJsonArgs>();
  c = registry.Add(group,
                   "geojson",
                   "A run's (or every run of a survey's) building-frame "
                   "trajectory, the landmarks and fingerprint sites as "
                   "GeoJSON in WGS84 (needs the manifest's georeference)",
                   [geo] { return RunExportGeoJson(*geo); });
  c->add_option("RUN", geo->run, "Run id");
  c->add_option("--survey", geo->survey, "Every run of this survey instead");
  c->add_option("--data", geo->data, "Data directory")->required();
  c->add_option("-o,--output", geo->output, "Output file ('-': stdout)")
      ->capture_default_str();
  auto map = std::make_shared<ExportArgs>();
  map->output.clear();
  c = registry.Add(group,
                   "map",
                   "A run's occupancy grid as a nav2 map_server map (YAML + "
                   "PGM next to it)",
                   [map] { return RunExportMap(*map); });
  c->add_option("RUN", map->what, "Run id")->required();
  c->add_option("--data", map->data, "Data directory")->required();
  c->add_option("-o,--output", map->output, "The YAML file (floor.yaml)")
      ->required();
}

}  // namespace

void RegisterRunCommands(CommandRegistry& registry) {
  RegisterRunAndRuns(registry);
  CLI::App* group = registry.AddGroup(
      "export", "Write a run's or a survey's results to files");
  RegisterPoseExports(registry, group);
  RegisterFingerprintMapCommands(registry);
  RegisterMapExports(registry, group);
}

}  // namespace rfs::cli
