// rfsurvey demo: the whole mission on the embedded default. A server on
// loopback with a fresh data directory, a simulated office survey and a
// next-day walk, the survey uploaded through the real resumable upload,
// every SLAM variant of this build run as a job, one table and the plots;
// then the server stays up for the viewer until Ctrl-C (or --exit).
#include <signal.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <stdlib.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "cli/app.h"
#include "cli/commands.h"
#include "cli/fingerprint_io.h"
#include "fingerprint/evaluation.h"
#include "ingest/bundle_reader.h"
#include "server/auth/auth.h"
#include "server/http/httplib_include.h"
#include "server/server.h"
#include "server/upload/upload_client.h"
#include "sim/plot.h"
#include "sim/simulator.h"
#include "sim/world.h"
#include "slam/evaluation.h"
#include "storage/data_dir.h"

namespace rfs::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct DemoArgs {
  std::string data;
  std::string out = "demo-out";
  std::string listen_host = "127.0.0.1";
  int port = 8080;
  double duration_s = 360;
  uint64_t seed = 1;
  bool exit_at_end = false;
};

class Steps {
 public:
  explicit Steps(int total) : total_(total) {}
  void Begin(const std::string& what) {
    ++n_;
    std::fprintf(stderr, "[%d/%d] %s\n", n_, total_, what.c_str());
  }
  void Note(const std::string& line) {
    const double s =
        std::chrono::duration<double>(Clock::now() - start_).count();
    std::fprintf(stderr, "      %6.1fs  %s\n", s, line.c_str());
  }

 private:
  const int total_;
  int n_ = 0;
  const Clock::time_point start_ = Clock::now();
};

StatusOr<nlohmann::json> GetJson(httplib::Client& c, const std::string& path) {
  auto res = c.Get(path);
  if (!res) {
    return FailedPreconditionError("GET " + path + ": " +
                                   httplib::to_string(res.error()));
  }
  nlohmann::json j = nlohmann::json::parse(res->body, nullptr, false);
  if (res->status != 200 || j.is_discarded()) {
    return InternalError("GET " + path + " answered " +
                         std::to_string(res->status) + ": " + res->body);
  }
  return j;
}

// Polls a job until it is no longer queued or running, noting each new
// stage; its final JSON.
StatusOr<nlohmann::json> WaitForJob(httplib::Client& c,
                                    int64_t job,
                                    const std::string& name,
                                    Steps& steps) {
  std::string last_stage;
  while (true) {
    RFS_ASSIGN_OR_RETURN(nlohmann::json j,
                         GetJson(c, "/api/v1/jobs/" + std::to_string(job)));
    const std::string state = j["state"];
    const std::string stage = j.value("stage", "");
    if (stage != last_stage && !stage.empty()) {
      last_stage = stage;
      steps.Note(name + ": " + stage);
    }
    if (state != "queued" && state != "running") return j;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
}

// One localisation method's errors on the next-day walk.
struct LocateRow {
  std::string method;
  std::vector<double> errors_m;
  int failed = 0;
};

struct RunRow {
  std::string variant;
  int64_t run_id = 0;
  std::string state;
  double ate_m = -1;
  std::string frame;
  // A map-frame run placed by its known start alone (ate_origin): its error
  // in the building without QR registration.
  double from_start_m = -1;
  double seconds = 0;
  std::vector<Eigen::Vector2d> building_points;
};

// The run's trajectory in the building frame: its own when it is registered
// (+qr), else the map-frame one SE(2)-aligned to the ground truth, as the
// metrics do, so every variant can be drawn over the floor plan.
StatusOr<std::vector<Eigen::Vector2d>> BuildingPoints(
    httplib::Client& c,
    int64_t run_id,
    const RunRow& row,
    const slam::Trajectory& gt) {
  const std::string base = "/api/v1/runs/" + std::to_string(run_id);
  const bool building = row.frame == "building";
  RFS_ASSIGN_OR_RETURN(nlohmann::json t,
                       GetJson(c,
                               base + "/trajectory?format=json&frame=" +
                                   (building ? "building" : "map")));
  slam::Trajectory est;
  for (const auto& p : t["poses"]) {
    est.push_back(
        {Time::FromNs(p[0].get<int64_t>()),
         Rigid3d::FromRigid2(Rigid2d(
             p[1].get<double>(), p[2].get<double>(), p[3].get<double>()))});
  }
  std::vector<Eigen::Vector2d> out;
  if (building) {
    for (const auto& p : est)
      out.push_back(p.frame_T_body.translation().head<2>());
    return out;
  }
  slam::AteOptions o;
  o.alignment = slam::Alignment::kSe2;
  o.association.max_difference = Duration::FromMilliseconds(30);
  RFS_ASSIGN_OR_RETURN(slam::AteResult ate, slam::ComputeAte(est, gt, o));
  for (const auto& p : ate.aligned_estimate) {
    out.push_back(p.frame_T_body.translation().head<2>());
  }
  return out;
}

int RunDemo(const DemoArgs& a) {
  spdlog::set_default_logger(spdlog::stderr_color_mt("rfsurvey"));
  spdlog::set_level(spdlog::level::warn);
  Steps steps(7);
  const auto t0 = Clock::now();

  std::filesystem::path data = a.data;
  std::error_code ec;
  if (data.empty()) {
    char tmpl[] = "/tmp/rfsurvey-demo-XXXXXX";
    if (::mkdtemp(tmpl) == nullptr) {
      return ReportError(IoError("cannot make a temporary directory"));
    }
    data = tmpl;
  } else if (std::filesystem::exists(data, ec) &&
             !std::filesystem::is_empty(data, ec)) {
    return ReportError(
        InvalidArgumentError("the demo wants a fresh data directory; " +
                                 data.string() + " is not empty",
                             "--data"));
  }
  const std::filesystem::path out = a.out;
  std::filesystem::create_directories(out, ec);
  if (ec) return ReportError(IoError(ec.message(), out.string()));

  // 1. The server.
  steps.Begin("starting the server on " + a.listen_host + ":" +
              std::to_string(a.port) + " with data in " + data.string());
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  ::signal(SIGPIPE, SIG_IGN);
  server::ServerOptions so;
  so.data_dir = data;
  so.http.host = a.listen_host;
  so.http.port = a.port;
  so.access_log = "";
  so.fsync_chunks = false;
  auto srv = server::Server::Create(so);
  if (!srv.ok()) return ReportError(srv.status());
  std::map<std::string, std::string> tokens;
  {
    auto dir = storage::DataDir::Open(data, false);
    if (!dir.ok()) return ReportError(dir.status());
    for (auto [name, scope] :
         {std::pair{"demo-robot", storage::TokenScope::kUpload},
          std::pair{"demo-analyst", storage::TokenScope::kAnalyst}}) {
      auto t = server::auth::CreateToken(dir->db(), name, scope);
      if (!t.ok()) return ReportError(t.status());
      tokens[name] = t->secret;
    }
  }
  if (Status s = (*srv)->Start(); !s.ok()) return ReportError(s);
  const std::string url = (*srv)->url();
  steps.Note("listening on " + url);

  // 2. The survey and the next-day walk, in one radio environment.
  steps.Begin("simulating the office survey (" +
              std::to_string(static_cast<int>(a.duration_s)) +
              " s) and a next-day walk");
  sim::SimulationOptions survey_options;
  survey_options.duration_s = a.duration_s;
  survey_options.seed = a.seed;
  survey_options.environment_seed = a.seed;
  const auto survey_path = out / "survey.tar";
  int last = -1;
  auto survey = sim::Simulate(survey_options, survey_path, [&](double f) {
    const int pct = static_cast<int>(f * 100);
    if (pct / 20 != last / 20) {
      last = pct;
      steps.Note("survey " + std::to_string(pct) + "%");
    }
  });
  if (!survey.ok()) return ReportError(survey.status());
  steps.Note(survey->summary.survey_id + ": " +
             std::to_string(survey->summary.frames) + " frames, " +
             std::to_string(static_cast<int>(survey->summary.distance_m)) +
             " m, " + std::to_string(survey->summary.wifi_scans) +
             " WiFi scans");
  sim::SimulationOptions walk_options = survey_options;
  walk_options.kind = sim::SurveyKind::kNextDayWalk;
  // WiFi only, so cheap: long enough that the walker passes the corridors
  // the robot surveyed however short the survey.
  walk_options.duration_s = std::max(600.0, a.duration_s);
  walk_options.seed = a.seed + 1;
  const auto walk_path = out / "walk.tar";
  auto walk = sim::Simulate(walk_options, walk_path);
  if (!walk.ok()) return ReportError(walk.status());
  steps.Note(walk->summary.survey_id + ": " +
             std::to_string(walk->summary.wifi_scans) + " WiFi scans");

  // 3. The upload, as the robot does it.
  steps.Begin("uploading the survey with the resumable upload client");
  server::upload::UploadClientOptions uo;
  uo.server_url = url;
  uo.token = tokens["demo-robot"];
  std::string last_phase;
  uo.on_progress = [&](const server::upload::UploadProgress& p) {
    const bool done = p.acknowledged_bytes == p.total_bytes;
    if (p.phase == last_phase && !(p.phase == "uploading" && done)) return;
    if (p.phase == "uploading" && !done && last_phase == "uploading") return;
    last_phase = p.phase;
    steps.Note(p.phase + " " + std::to_string(p.acknowledged_bytes >> 20) +
               "/" + std::to_string(p.total_bytes >> 20) + " MiB");
  };
  const auto uploaded = server::upload::UploadBundle(survey_path, uo);
  if (!uploaded.status.ok()) return ReportError(uploaded.status);
  steps.Note("ingested as survey " + uploaded.survey_id);

  // 4. Every variant as a job.
  httplib::Client c(url);
  c.set_bearer_token_auth(tokens["demo-analyst"]);
  c.set_read_timeout(60, 0);
  auto variants = GetJson(c, "/api/v1/variants");
  if (!variants.ok()) return ReportError(variants.status());
  std::vector<std::string> names;
  for (const auto& v : (*variants)["variants"]) {
    // The ground truth "variant" is the reference, not a SLAM result: it
    // only stands in for a registered run below when there is none.
    if (v["name"] != "groundtruth") names.push_back(v["name"]);
  }
  steps.Begin("running " + std::to_string(names.size()) +
              " SLAM variants as jobs");
  slam::Trajectory gt;
  for (const auto& s : survey->truth) {
    gt.push_back({s.t, Rigid3d::FromRigid2(s.building_T_base)});
  }
  std::vector<RunRow> rows;
  // The base variants go to the server's two job workers at once; then the
  // +qr variants, each registering its base's run instead of computing the
  // base again. Each row's time is its job's own, from the first poll that
  // saw it running to the one that saw it end.
  struct Pending {
    RunRow row;
    int64_t job = 0;
    Clock::time_point posted;
    std::optional<Clock::time_point> started;
    std::string last_stage;
    bool finished = false;
  };
  auto run_batch = [&](bool qr) -> Status {
    std::vector<Pending> pending;
    for (const std::string& name : names) {
      if (name.ends_with("+qr") != qr) continue;
      nlohmann::json spec = {{"survey_id", uploaded.survey_id},
                             {"variant", name},
                             {"seed", a.seed}};
      if (qr) {
        const std::string base = name.substr(0, name.size() - 3);
        for (const RunRow& r : rows) {
          if (r.variant == base && r.state == "done") {
            spec["options"] = {{"source_run", r.run_id}};
          }
        }
      }
      // The demo's RGB-D odometry uses ORB features: SIFT costs about 0.3 s
      // a frame on this machine (docs/algorithms.md), too slow for a demo.
      if (name == "rgbd") spec["options"] = {{"features", {{"type", "orb"}}}};
      auto res = c.Post("/api/v1/runs", spec.dump(), "application/json");
      if (!res || res->status != 201) {
        steps.Note(name + ": refused: " + (res ? res->body : "no answer"));
        continue;
      }
      const auto created = nlohmann::json::parse(res->body);
      Pending p;
      p.row.variant = name;
      p.row.run_id = created["id"];
      p.job = created["job_id"];
      p.posted = Clock::now();
      pending.push_back(std::move(p));
    }
    size_t left = pending.size();
    while (left > 0) {
      for (Pending& p : pending) {
        if (p.finished) continue;
        RFS_ASSIGN_OR_RETURN(
            nlohmann::json j,
            GetJson(c, "/api/v1/jobs/" + std::to_string(p.job)));
        const std::string state = j["state"];
        const std::string stage = j.value("stage", "");
        if (state == "running" && !p.started) p.started = Clock::now();
        if (stage != p.last_stage && !stage.empty()) {
          p.last_stage = stage;
          steps.Note(p.row.variant + ": " + stage);
        }
        if (state == "queued" || state == "running") continue;
        p.finished = true;
        --left;
        RunRow& row = p.row;
        row.state = state;
        row.seconds = std::chrono::duration<double>(
                          Clock::now() - p.started.value_or(p.posted))
                          .count();
        RFS_ASSIGN_OR_RETURN(
            nlohmann::json run,
            GetJson(c, "/api/v1/runs/" + std::to_string(row.run_id)));
        const auto& m = run["metrics"];
        for (const char* key : {"ate_building", "ate_map"}) {
          if (m.contains(key) && m[key].contains("rmse")) {
            row.ate_m = m[key]["rmse"];
            row.frame = std::string(key) == "ate_building" ? "building" : "map";
            break;
          }
        }
        if (row.frame == "map" && m.contains("ate_origin") &&
            m["ate_origin"].contains("rmse")) {
          row.from_start_m = m["ate_origin"]["rmse"];
        }
        if (row.state == "done") {
          auto pts = BuildingPoints(c, row.run_id, row, gt);
          if (pts.ok()) row.building_points = std::move(*pts);
        } else {
          steps.Note(row.variant + ": " + row.state + ": " + j["error"].dump());
        }
      }
      if (left > 0) std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    for (Pending& p : pending) rows.push_back(std::move(p.row));
    return Status::Ok();
  };
  if (Status s = run_batch(false); !s.ok()) return ReportError(s);
  if (Status s = run_batch(true); !s.ok()) return ReportError(s);
  std::sort(rows.begin(), rows.end(), [](const RunRow& x, const RunRow& y) {
    return x.variant < y.variant;
  });

  // 5. The fingerprint map from the best registered run, and the next-day
  // walk located through POST /api/v1/locate.
  steps.Begin("building a fingerprint map and locating the next-day walk");
  const RunRow* best = nullptr;
  for (const RunRow& r : rows) {
    if (r.state == "done" && r.frame == "building" && r.ate_m >= 0 &&
        (best == nullptr || r.ate_m < best->ate_m)) {
      best = &r;
    }
  }
  int64_t map_run = 0;
  std::string map_source;
  if (best != nullptr) {
    map_run = best->run_id;
    char text[160];
    std::snprintf(text,
                  sizeof text,
                  "%s run %lld (building-frame ATE %.3f m)",
                  best->variant.c_str(),
                  static_cast<long long>(best->run_id),
                  best->ate_m);
    map_source = text;
  } else {
    // No variant registers the trajectory to the building yet: the survey's
    // ground truth places the sites, and the table says so.
    auto res = c.Post("/api/v1/runs",
                      nlohmann::json{{"survey_id", uploaded.survey_id},
                                     {"variant", "groundtruth"}}
                          .dump(),
                      "application/json");
    if (!res || res->status != 201) {
      return ReportError(InternalError("the groundtruth run was refused: " +
                                       (res ? res->body : "")));
    }
    const auto created = nlohmann::json::parse(res->body);
    auto waited = WaitForJob(c, created["job_id"], "groundtruth", steps);
    if (!waited.ok()) return ReportError(waited.status());
    map_run = created["id"];
    map_source =
        "the survey's ground truth (no run is registered to the "
        "building)";
  }
  steps.Note("map from " + map_source);
  auto map_res = c.Post("/api/v1/fingerprint-maps",
                        nlohmann::json{{"run_id", map_run}}.dump(),
                        "application/json");
  if (!map_res || map_res->status != 202) {
    return ReportError(InternalError("the fingerprint map was refused: " +
                                     (map_res ? map_res->body : "")));
  }
  const auto map_created = nlohmann::json::parse(map_res->body);
  const std::string map_id = map_created["fingerprint_map"]["id"];
  auto map_job =
      WaitForJob(c, map_created["job"]["id"], "fingerprint map", steps);
  if (!map_job.ok()) return ReportError(map_job.status());
  if ((*map_job)["state"] != "done") {
    return ReportError(
        InternalError("the fingerprint map failed: " + map_job->dump()));
  }
  ingest::MemorySink walk_sink;
  ingest::ValidationReport walk_report;
  auto walk_read = ingest::ReadBundle(
      walk_path, ingest::BundleReaderOptions{}, walk_sink, walk_report);
  if (!walk_read.ok()) return ReportError(walk_read.status());
  std::vector<fingerprint::StampedPose2d> walk_truth;
  for (const GroundTruthPose& p : walk_sink.groundtruth) {
    if (!walk_truth.empty() && p.t <= walk_truth.back().t) continue;
    walk_truth.push_back({p.t, p.reference_T_body.ToRigid2()});
  }
  const auto all_windows = fingerprint::QueriesAlongTrajectory(
      walk_sink.wifi_scans, walk_truth, 3.0, 2.0);
  // The walk roams the whole office; the robot surveyed part of it. Only
  // windows within 2 m of the surveyed path are asked (a map says nothing
  // of places it never saw), as in the paper's corridor figures.
  std::vector<const fingerprint::LabelledQuery*> windows;
  for (const auto& q : all_windows) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const auto& t : survey->truth) {
      nearest = std::min(
          nearest, (t.building_T_base.translation() - q.position_m).norm());
    }
    if (nearest < 2.0) windows.push_back(&q);
  }
  std::vector<LocateRow> located;
  for (const char* method : {"kl", "knn", "horus"}) {
    LocateRow row;
    row.method = method;
    for (const fingerprint::LabelledQuery* q : windows) {
      nlohmann::json readings = nlohmann::json::array();
      for (const WifiScan& scan : q->scans) {
        for (const WifiReading& r : scan.readings) {
          nlohmann::json reading = {{"bssid", r.bssid.ToString()},
                                    {"rssi_dbm", r.rssi_dbm},
                                    {"t", scan.t.seconds()}};
          if (r.noise_dbm) reading["noise_dbm"] = *r.noise_dbm;
          readings.push_back(std::move(reading));
        }
      }
      auto res = c.Post(
          "/api/v1/locate",
          nlohmann::json{
              {"map", map_id}, {"method", method}, {"readings", readings}}
              .dump(),
          "application/json");
      if (!res || res->status != 200) {
        ++row.failed;
        continue;
      }
      const auto got = nlohmann::json::parse(res->body);
      row.errors_m.push_back(
          (Eigen::Vector2d(got["position"]["x_m"], got["position"]["y_m"]) -
           q->position_m)
              .norm());
    }
    steps.Note(std::string(method) + ": " +
               std::to_string(row.errors_m.size()) + " windows located");
    located.push_back(std::move(row));
  }
  std::vector<std::pair<std::string, std::vector<double>>> curves;
  for (const LocateRow& r : located) curves.push_back({r.method, r.errors_m});
  const auto cdf_path = out / "localisation_cdf.png";
  auto cdf = PlotErrorCdfPng(
      curves,
      "next-day walk, " + std::to_string(windows.size()) + " windows of 3 s");
  if (!cdf.ok()) return ReportError(cdf.status());
  {
    std::ofstream f(cdf_path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(cdf->data()),
            static_cast<std::streamsize>(cdf->size()));
    if (!f) return ReportError(IoError("cannot write", cdf_path.string()));
  }

  // 6. The plots.
  steps.Begin("drawing the plots into " + out.string());
  sim::PlotOptions po;
  // One colour per variant (eight of them), distinct on the white plan.
  static constexpr std::array<std::array<uint8_t, 3>, 10> kColours = {
      {{220, 30, 30},
       {30, 120, 220},
       {20, 160, 60},
       {230, 140, 0},
       {150, 40, 200},
       {0, 170, 170},
       {140, 90, 40},
       {240, 80, 170},
       {90, 90, 90},
       {170, 170, 0}}};
  for (size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].building_points.empty()) continue;
    po.tracks.push_back({rows[i].variant + " (" + rows[i].frame + ")",
                         kColours[i % kColours.size()],
                         rows[i].building_points});
  }
  auto world = sim::MakeWorld(survey_options.world);
  if (!world.ok()) return ReportError(world.status());
  const auto plan = out / "trajectories.png";
  if (Status s = sim::WritePlanPng(
          *world, survey->access_points, survey->truth, po, plan);
      !s.ok()) {
    return ReportError(s);
  }
  steps.Note("wrote " + plan.string());

  steps.Note("wrote " + cdf_path.string());

  // 7. The table.
  steps.Begin("results");
  // ATE: building-frame runs as they are, map-frame runs after their best
  // SE(2) fit to the truth; "from start": a map-frame run placed by its
  // start alone, what it can say in the building without the codes.
  std::printf("\n%-28s %6s %10s %10s %10s %10s %15s\n",
              "variant",
              "run",
              "state",
              "ATE (m)",
              "frame",
              "time (s)",
              "from start (m)");
  for (const RunRow& r : rows) {
    char ate[32] = "-";
    char from_start[32] = "-";
    if (r.ate_m >= 0) std::snprintf(ate, sizeof ate, "%.3f", r.ate_m);
    if (r.from_start_m >= 0) {
      std::snprintf(from_start, sizeof from_start, "%.3f", r.from_start_m);
    }
    std::printf("%-28s %6lld %10s %10s %10s %10.1f %15s\n",
                r.variant.c_str(),
                static_cast<long long>(r.run_id),
                r.state.c_str(),
                ate,
                r.frame.c_str(),
                r.seconds,
                from_start);
  }
  std::printf(
      "\nlocalisation of the next-day walk: %zu of %zu windows of 3 s "
      "within 2 m of the surveyed path; map %s from %s\n",
      windows.size(),
      all_windows.size(),
      map_id.c_str(),
      map_source.c_str());
  std::printf("%-28s %10s %10s %10s %8s\n",
              "method",
              "median (m)",
              "P90 (m)",
              "mean (m)",
              "failed");
  for (const LocateRow& r : located) {
    const auto st = fingerprint::ComputeErrorStats(r.errors_m, {}, {});
    std::printf("%-28s %10.2f %10.2f %10.2f %8d\n",
                r.method.c_str(),
                st.median_m,
                st.p90_m,
                st.mean_m,
                r.failed);
  }
  const double total = std::chrono::duration<double>(Clock::now() - t0).count();
  std::printf("\ndemo took %.1f s; plots in %s\n", total, out.string().c_str());
  std::printf("viewer: %s/   analyst token: %s\n",
              url.c_str(),
              tokens["demo-analyst"].c_str());
  std::fflush(stdout);

  if (!a.exit_at_end) {
    std::fprintf(stderr, "the server keeps running; Ctrl-C stops it\n");
    int sig = 0;
    sigwait(&stop_signals, &sig);
  }
  (*srv)->Shutdown(std::chrono::seconds(10));
  return kExitOk;
}

}  // namespace

void RegisterDemoCommands(CommandRegistry& registry) {
  auto a = std::make_shared<DemoArgs>();
  CLI::App* c = registry.Add(
      nullptr,
      "demo",
      "The whole mission on a simulated office: server, upload, SLAM "
      "variants, results table and plots",
      [a] { return RunDemo(*a); });
  c->add_option("--data",
                a->data,
                "A fresh data directory (default: a new one under /tmp)");
  c->add_option("--out", a->out, "Where the bundles and plots go")
      ->capture_default_str();
  c->add_option("--host", a->listen_host, "Listen address")
      ->capture_default_str();
  c->add_option("--port", a->port, "Listen port (0: any free one)")
      ->capture_default_str();
  c->add_option("--duration", a->duration_s, "Survey length in seconds")
      ->capture_default_str();
  c->add_option("--seed", a->seed, "Seed of the simulation and the runs")
      ->capture_default_str();
  c->add_flag("--exit",
              a->exit_at_end,
              "Stop the server at the end instead of waiting for Ctrl-C");
}

}  // namespace rfs::cli
