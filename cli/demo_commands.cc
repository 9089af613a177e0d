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

// What the steps hand on to each other.
struct Demo {
  explicit Demo(const DemoArgs& args) : a(args) {}
  const DemoArgs& a;
  Steps steps{7};
  const Clock::time_point t0 = Clock::now();
  std::filesystem::path data, out;
  sigset_t stop_signals{};
  std::unique_ptr<server::Server> server;
  std::map<std::string, std::string> tokens;
  std::string url;
  std::unique_ptr<httplib::Client> client;
  sim::SimulationOptions survey_options;
  std::optional<sim::SimulationResult> survey;
  std::filesystem::path survey_path, walk_path;
  std::string survey_id;
  slam::Trajectory truth;
  std::vector<RunRow> rows;
  int64_t map_run = 0;
  std::string map_source, map_id;
  size_t all_windows = 0;
  std::vector<fingerprint::LabelledQuery> windows;
  std::vector<LocateRow> located;
};

Status PrepareDirectories(Demo& d) {
  d.data = d.a.data;
  std::error_code ec;
  if (d.data.empty()) {
    char tmpl[] = "/tmp/rfsurvey-demo-XXXXXX";
    if (::mkdtemp(tmpl) == nullptr) {
      return IoError("cannot make a temporary directory");
    }
    d.data = tmpl;
  } else if (std::filesystem::exists(d.data, ec) &&
             !std::filesystem::is_empty(d.data, ec)) {
    return InvalidArgumentError("the demo wants a fresh data directory; " +
                                    d.data.string() + " is not empty",
                                "--data");
  }
  d.out = d.a.out;
  std::filesystem::create_directories(d.out, ec);
  if (ec) return IoError(ec.message(), d.out.string());
  return Status::Ok();
}

// 1. The server, with a robot's and an analyst's token.
Status StartServer(Demo& d) {
  d.steps.Begin("starting the server on " + d.a.listen_host + ":" +
                std::to_string(d.a.port) + " with data in " + d.data.string());
  sigemptyset(&d.stop_signals);
  sigaddset(&d.stop_signals, SIGINT);
  sigaddset(&d.stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &d.stop_signals, nullptr);
  ::signal(SIGPIPE, SIG_IGN);
  server::ServerOptions so;
  so.store.data = d.data;
  so.http.host = d.a.listen_host;
  so.http.port = d.a.port;
  so.access_log = "";
  so.fsync_chunks = false;
  RFS_ASSIGN_OR_RETURN(d.server, server::Server::Create(so));
  {
    RFS_ASSIGN_OR_RETURN(auto dir, storage::DataDir::Open(d.data, false));
    for (auto [name, scope] :
         {std::pair{"demo-robot", storage::TokenScope::kUpload},
          std::pair{"demo-analyst", storage::TokenScope::kAnalyst}}) {
      RFS_ASSIGN_OR_RETURN(auto t,
                           server::auth::CreateToken(dir.db(), name, scope));
      d.tokens[name] = t.secret;
    }
  }
  RFS_RETURN_IF_ERROR(d.server->Start());
  d.url = d.server->url();
  d.steps.Note("listening on " + d.url);
  d.client = std::make_unique<httplib::Client>(d.url);
  d.client->set_bearer_token_auth(d.tokens["demo-analyst"]);
  d.client->set_read_timeout(60, 0);
  return Status::Ok();
}

// 2. The survey and the next-day walk, in one radio environment.
Status SimulateSurveys(Demo& d) {
  d.steps.Begin("simulating the office survey (" +
                std::to_string(static_cast<int>(d.a.duration_s)) +
                " s) and a next-day walk");
  d.survey_options.duration_s = d.a.duration_s;
  d.survey_options.seed = d.a.seed;
  d.survey_options.environment_seed = d.a.seed;
  d.survey_path = d.out / "survey.tar";
  int last = -1;
  RFS_ASSIGN_OR_RETURN(
      d.survey, sim::Simulate(d.survey_options, d.survey_path, [&](double f) {
        const int pct = static_cast<int>(f * 100);
        if (pct / 20 != last / 20) {
          last = pct;
          d.steps.Note("survey " + std::to_string(pct) + "%");
        }
      }));
  const auto& summary = d.survey->summary;
  d.steps.Note(summary.survey_id + ": " + std::to_string(summary.frames) +
               " frames, " +
               std::to_string(static_cast<int>(summary.distance_m)) + " m, " +
               std::to_string(summary.wifi_scans) + " WiFi scans");
  for (const auto& s : d.survey->truth) {
    d.truth.push_back({s.t, Rigid3d::FromRigid2(s.building_T_base)});
  }
  sim::SimulationOptions walk_options = d.survey_options;
  walk_options.kind = sim::SurveyKind::kNextDayWalk;
  // WiFi only, so cheap: long enough that the walker passes the corridors
  // the robot surveyed however short the survey.
  walk_options.duration_s = std::max(600.0, d.a.duration_s);
  walk_options.seed = d.a.seed + 1;
  d.walk_path = d.out / "walk.tar";
  RFS_ASSIGN_OR_RETURN(auto walk, sim::Simulate(walk_options, d.walk_path));
  d.steps.Note(walk.summary.survey_id + ": " +
               std::to_string(walk.summary.wifi_scans) + " WiFi scans");
  return Status::Ok();
}

// 3. The upload, as the robot does it.
Status UploadSurvey(Demo& d) {
  d.steps.Begin("uploading the survey with the resumable upload client");
  server::upload::UploadClientOptions uo;
  uo.server_url = d.url;
  uo.token = d.tokens["demo-robot"];
  std::string last_phase;
  uo.on_progress = [&](const server::upload::UploadProgress& p) {
    const bool done = p.acknowledged_bytes == p.total_bytes;
    if (p.phase == last_phase && !(p.phase == "uploading" && done)) return;
    if (p.phase == "uploading" && !done && last_phase == "uploading") return;
    last_phase = p.phase;
    d.steps.Note(p.phase + " " + std::to_string(p.acknowledged_bytes >> 20) +
                 "/" + std::to_string(p.total_bytes >> 20) + " MiB");
  };
  const auto uploaded = server::upload::UploadBundle(d.survey_path, uo);
  RFS_RETURN_IF_ERROR(uploaded.status);
  d.survey_id = uploaded.survey_id;
  d.steps.Note("ingested as survey " + d.survey_id);
  return Status::Ok();
}

// A run posted as a job, until it ends. Its time is the job's own, from the
// first poll that saw it running to the one that saw it end.
struct Pending {
  RunRow row;
  int64_t job = 0;
  Clock::time_point posted;
  std::optional<Clock::time_point> started;
  std::string last_stage;
  bool finished = false;
};

// Posts every variant of `names` whose +qr-ness is `qr`; a +qr variant
// registers its base's finished run instead of computing the base again.
std::vector<Pending> PostRuns(Demo& d,
                              const std::vector<std::string>& names,
                              bool qr) {
  std::vector<Pending> pending;
  for (const std::string& name : names) {
    if (name.ends_with("+qr") != qr) continue;
    nlohmann::json spec = {
        {"survey_id", d.survey_id}, {"variant", name}, {"seed", d.a.seed}};
    if (qr) {
      const std::string base = name.substr(0, name.size() - 3);
      for (const RunRow& r : d.rows) {
        if (r.variant == base && r.state == "done") {
          spec["options"] = {{"source_run", r.run_id}};
        }
      }
    }
    // The demo's RGB-D odometry uses ORB features: SIFT costs about 0.3 s
    // a frame on this machine (docs/algorithms.md), too slow for a demo.
    if (name == "rgbd") spec["options"] = {{"features", {{"type", "orb"}}}};
    auto res = d.client->Post("/api/v1/runs", spec.dump(), "application/json");
    if (!res || res->status != 201) {
      d.steps.Note(name + ": refused: " + (res ? res->body : "no answer"));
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
  return pending;
}

// A finished run's row: its ATE in the frame it has, and its path in the
// building for the plot.
Status FillRow(Demo& d, RunRow& row, const nlohmann::json& job) {
  RFS_ASSIGN_OR_RETURN(
      nlohmann::json run,
      GetJson(*d.client, "/api/v1/runs/" + std::to_string(row.run_id)));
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
    auto pts = BuildingPoints(*d.client, row.run_id, row, d.truth);
    if (pts.ok()) row.building_points = std::move(*pts);
  } else {
    d.steps.Note(row.variant + ": " + row.state + ": " + job["error"].dump());
  }
  return Status::Ok();
}

Status AwaitRuns(Demo& d, std::vector<Pending>& pending) {
  size_t left = pending.size();
  while (left > 0) {
    for (Pending& p : pending) {
      if (p.finished) continue;
      RFS_ASSIGN_OR_RETURN(
          nlohmann::json j,
          GetJson(*d.client, "/api/v1/jobs/" + std::to_string(p.job)));
      const std::string state = j["state"];
      const std::string stage = j.value("stage", "");
      if (state == "running" && !p.started) p.started = Clock::now();
      if (stage != p.last_stage && !stage.empty()) {
        p.last_stage = stage;
        d.steps.Note(p.row.variant + ": " + stage);
      }
      if (state == "queued" || state == "running") continue;
      p.finished = true;
      --left;
      p.row.state = state;
      p.row.seconds = std::chrono::duration<double>(
                          Clock::now() - p.started.value_or(p.posted))
                          .count();
      RFS_RETURN_IF_ERROR(FillRow(d, p.row, j));
    }
    if (left > 0) std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  for (Pending& p : pending) d.rows.push_back(std::move(p.row));
  return Status::Ok();
}

// 4. Every variant as a job: the base variants go to the server's two job
// workers at once, then the +qr variants.
Status RunVariants(Demo& d) {
  RFS_ASSIGN_OR_RETURN(nlohmann::json variants,
                       GetJson(*d.client, "/api/v1/variants"));
  std::vector<std::string> names;
  for (const auto& v : variants["variants"]) {
    // The ground truth "variant" is the reference, not a SLAM result: it
    // only stands in for a registered run below when there is none.
    if (v["name"] != "groundtruth") names.push_back(v["name"]);
  }
  d.steps.Begin("running " + std::to_string(names.size()) +
                " SLAM variants as jobs");
  for (bool qr : {false, true}) {
    std::vector<Pending> pending = PostRuns(d, names, qr);
    RFS_RETURN_IF_ERROR(AwaitRuns(d, pending));
  }
  std::sort(d.rows.begin(), d.rows.end(), [](const RunRow& x, const RunRow& y) {
    return x.variant < y.variant;
  });
  return Status::Ok();
}

// The run the fingerprint map is built from: the best one registered to the
// building, else the survey's ground truth (and the table says so).
Status ChooseMapRun(Demo& d) {
  const RunRow* best = nullptr;
  for (const RunRow& r : d.rows) {
    if (r.state == "done" && r.frame == "building" && r.ate_m >= 0 &&
        (best == nullptr || r.ate_m < best->ate_m)) {
      best = &r;
    }
  }
  if (best != nullptr) {
    d.map_run = best->run_id;
    char text[160];
    std::snprintf(text,
                  sizeof text,
                  "%s run %lld (building-frame ATE %.3f m)",
                  best->variant.c_str(),
                  static_cast<long long>(best->run_id),
                  best->ate_m);
    d.map_source = text;
    return Status::Ok();
  }
  auto res = d.client->Post(
      "/api/v1/runs",
      nlohmann::json{{"survey_id", d.survey_id}, {"variant", "groundtruth"}}
          .dump(),
      "application/json");
  if (!res || res->status != 201) {
    return InternalError("the groundtruth run was refused: " +
                         (res ? res->body : ""));
  }
  const auto created = nlohmann::json::parse(res->body);
  RFS_ASSIGN_OR_RETURN(
      nlohmann::json job,
      WaitForJob(*d.client, created["job_id"], "groundtruth", d.steps));
  if (job["state"] != "done") {
    return InternalError("the groundtruth run failed: " + job.dump());
  }
  d.map_run = created["id"];
  d.map_source =
      "the survey's ground truth (no run is registered to the building)";
  return Status::Ok();
}

// 5a. The fingerprint map, as a job.
Status BuildMap(Demo& d) {
  d.steps.Begin("building a fingerprint map and locating the next-day walk");
  RFS_RETURN_IF_ERROR(ChooseMapRun(d));
  d.steps.Note("map from " + d.map_source);
  auto res = d.client->Post("/api/v1/fingerprint-maps",
                            nlohmann::json{{"run_id", d.map_run}}.dump(),
                            "application/json");
  if (!res || res->status != 202) {
    return InternalError("the fingerprint map was refused: " +
                         (res ? res->body : ""));
  }
  const auto created = nlohmann::json::parse(res->body);
  d.map_id = created["fingerprint_map"]["id"];
  RFS_ASSIGN_OR_RETURN(
      nlohmann::json job,
      WaitForJob(*d.client, created["job"]["id"], "fingerprint map", d.steps));
  if (job["state"] != "done") {
    return InternalError("the fingerprint map failed: " + job.dump());
  }
  return Status::Ok();
}

// The walk's windows of 3 s within 2 m of the surveyed path: the walk roams
// the whole office, the robot surveyed part of it, and a map says nothing of
// places it never saw (as in the paper's corridor figures).
Status WalkWindows(Demo& d) {
  ingest::MemorySink sink;
  ingest::ValidationReport report;
  RFS_RETURN_IF_ERROR(ingest::ReadBundle(
      d.walk_path, ingest::BundleReaderOptions{}, sink, report));
  std::vector<fingerprint::StampedPose2d> walk_truth;
  for (const GroundTruthPose& p : sink.Of<streams::GroundTruth>()) {
    if (!walk_truth.empty() && p.t <= walk_truth.back().t) continue;
    walk_truth.push_back({p.t, p.reference_T_body.ToRigid2()});
  }
  const auto all = fingerprint::QueriesAlongTrajectory(
      sink.Of<streams::Wifi>(), walk_truth, 3.0, 2.0);
  d.all_windows = all.size();
  for (const auto& q : all) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const auto& t : d.survey->truth) {
      nearest = std::min(
          nearest, (t.building_T_base.translation() - q.position_m).norm());
    }
    if (nearest < 2.0) d.windows.push_back(q);
  }
  return Status::Ok();
}

// One method's answers to every window through POST /api/v1/locate.
LocateRow LocateWindows(Demo& d, const char* method) {
  LocateRow row;
  row.method = method;
  for (const fingerprint::LabelledQuery& q : d.windows) {
    nlohmann::json readings = nlohmann::json::array();
    for (const WifiScan& scan : q.scans) {
      for (const WifiReading& r : scan.readings) {
        nlohmann::json reading = {{"bssid", r.bssid.ToString()},
                                  {"rssi_dbm", r.rssi_dbm},
                                  {"t", scan.t.seconds()}};
        if (r.noise_dbm) reading["noise_dbm"] = *r.noise_dbm;
        readings.push_back(std::move(reading));
      }
    }
    auto res = d.client->Post(
        "/api/v1/locate",
        nlohmann::json{
            {"map", d.map_id}, {"method", method}, {"readings", readings}}
            .dump(),
        "application/json");
    if (!res || res->status != 200) {
      ++row.failed;
      continue;
    }
    const auto got = nlohmann::json::parse(res->body);
    row.errors_m.push_back(
        (Eigen::Vector2d(got["position"]["x_m"], got["position"]["y_m"]) -
         q.position_m)
            .norm());
  }
  d.steps.Note(std::string(method) + ": " +
               std::to_string(row.errors_m.size()) + " windows located");
  return row;
}

Status WriteFile(const std::filesystem::path& path,
                 const std::vector<uint8_t>& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(bytes.data()),
          static_cast<std::streamsize>(bytes.size()));
  if (!f) return IoError("cannot write", path.string());
  return Status::Ok();
}

// 5b. The next-day walk located with each method, and its error CDF.
Status LocateWalk(Demo& d) {
  RFS_RETURN_IF_ERROR(WalkWindows(d));
  for (const char* method : {"kl", "knn", "horus"}) {
    d.located.push_back(LocateWindows(d, method));
  }
  std::vector<std::pair<std::string, std::vector<double>>> curves;
  for (const LocateRow& r : d.located) curves.push_back({r.method, r.errors_m});
  RFS_ASSIGN_OR_RETURN(
      auto cdf,
      PlotErrorCdfPng(curves,
                      "next-day walk, " + std::to_string(d.windows.size()) +
                          " windows of 3 s"));
  return WriteFile(d.out / "localisation_cdf.png", cdf);
}

// 6. Every run's path over the floor plan.
Status DrawPlots(Demo& d) {
  d.steps.Begin("drawing the plots into " + d.out.string());
  sim::PlotOptions po;
  // One colour per variant, distinct on the white plan.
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
  for (size_t i = 0; i < d.rows.size(); ++i) {
    if (d.rows[i].building_points.empty()) continue;
    po.tracks.push_back({d.rows[i].variant + " (" + d.rows[i].frame + ")",
                         kColours[i % kColours.size()],
                         d.rows[i].building_points});
  }
  RFS_ASSIGN_OR_RETURN(auto world, sim::MakeWorld(d.survey_options.world));
  const auto plan = d.out / "trajectories.png";
  RFS_RETURN_IF_ERROR(sim::WritePlanPng(
      world, d.survey->access_points, d.survey->truth, po, plan));
  d.steps.Note("wrote " + plan.string());
  d.steps.Note("wrote " + (d.out / "localisation_cdf.png").string());
  return Status::Ok();
}

// ATE: building-frame runs as they are, map-frame runs after their best SE(2)
// fit to the truth; "from start": a map-frame run placed by its start alone,
// what it can say in the building without the codes.
void PrintRuns(const std::vector<RunRow>& rows) {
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
}

// 7. The tables.
void PrintResults(Demo& d) {
  d.steps.Begin("results");
  PrintRuns(d.rows);
  std::printf(
      "\nlocalisation of the next-day walk: %zu of %zu windows of 3 s "
      "within 2 m of the surveyed path; map %s from %s\n",
      d.windows.size(),
      d.all_windows,
      d.map_id.c_str(),
      d.map_source.c_str());
  std::printf("%-28s %10s %10s %10s %8s\n",
              "method",
              "median (m)",
              "P90 (m)",
              "mean (m)",
              "failed");
  for (const LocateRow& r : d.located) {
    const auto st = fingerprint::ComputeErrorStats(r.errors_m, {}, {});
    std::printf("%-28s %10.2f %10.2f %10.2f %8d\n",
                r.method.c_str(),
                st.median_m,
                st.p90_m,
                st.mean_m,
                r.failed);
  }
  const double total =
      std::chrono::duration<double>(Clock::now() - d.t0).count();
  std::printf(
      "\ndemo took %.1f s; plots in %s\n", total, d.out.string().c_str());
  std::printf("viewer: %s/   analyst token: %s\n",
              d.url.c_str(),
              d.tokens["demo-analyst"].c_str());
  std::fflush(stdout);
}

Status RunDemoSteps(Demo& d) {
  RFS_RETURN_IF_ERROR(PrepareDirectories(d));
  RFS_RETURN_IF_ERROR(StartServer(d));
  RFS_RETURN_IF_ERROR(SimulateSurveys(d));
  RFS_RETURN_IF_ERROR(UploadSurvey(d));
  RFS_RETURN_IF_ERROR(RunVariants(d));
  RFS_RETURN_IF_ERROR(BuildMap(d));
  RFS_RETURN_IF_ERROR(LocateWalk(d));
  RFS_RETURN_IF_ERROR(DrawPlots(d));
  PrintResults(d);
  return Status::Ok();
}

int RunDemo(const DemoArgs& a) {
  spdlog::set_default_logger(spdlog::stderr_color_mt("rfsurvey"));
  spdlog::set_level(spdlog::level::warn);
  Demo d(a);
  if (Status s = RunDemoSteps(d); !s.ok()) return ReportError(s);
  if (!a.exit_at_end) {
    std::fprintf(stderr, "the server keeps running; Ctrl-C stops it\n");
    int sig = 0;
    sigwait(&d.stop_signals, &sig);
  }
  d.server->Shutdown(std::chrono::seconds(10));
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
