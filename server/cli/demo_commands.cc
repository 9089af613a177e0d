// rfsurvey demo: the whole mission on the embedded default. A server on
// loopback with a fresh data directory, a simulated office survey and a
// next-day walk, the survey uploaded through the real resumable upload,
// every SLAM variant of this build run as a job, one table and the plots;
// then the server stays up for the viewer until Ctrl-C (or --exit).
#include <signal.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <stdlib.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "server/auth/auth.h"
#include "server/cli/app.h"
#include "server/cli/commands.h"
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

struct RunRow {
  std::string variant;
  int64_t run_id = 0;
  std::string state;
  double ate_m = -1;
  std::string frame;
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
  Steps steps(6);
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
  for (const auto& v : (*variants)["variants"]) names.push_back(v["name"]);
  steps.Begin("running " + std::to_string(names.size()) +
              " SLAM variants as jobs");
  slam::Trajectory gt;
  for (const auto& s : survey->truth) {
    gt.push_back({s.t, Rigid3d::FromRigid2(s.building_T_base)});
  }
  std::vector<RunRow> rows;
  for (const std::string& name : names) {
    RunRow row;
    row.variant = name;
    const nlohmann::json spec = {
        {"survey_id", uploaded.survey_id}, {"variant", name}, {"seed", a.seed}};
    auto res = c.Post("/api/v1/runs", spec.dump(), "application/json");
    if (!res || res->status != 201) {
      steps.Note(name + ": refused: " + (res ? res->body : "no answer"));
      continue;
    }
    const auto posted = Clock::now();
    const auto created = nlohmann::json::parse(res->body);
    row.run_id = created["id"];
    const int64_t job = created["job_id"];
    std::string last_stage;
    nlohmann::json j;
    while (true) {
      auto got = GetJson(c, "/api/v1/jobs/" + std::to_string(job));
      if (!got.ok()) return ReportError(got.status());
      j = *got;
      const std::string state = j["state"];
      const std::string stage = j.value("stage", "");
      if (stage != last_stage && !stage.empty()) {
        last_stage = stage;
        steps.Note(name + ": " + stage);
      }
      if (state != "queued" && state != "running") break;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    row.state = j["state"];
    auto run = GetJson(c, "/api/v1/runs/" + std::to_string(row.run_id));
    if (!run.ok()) return ReportError(run.status());
    const auto& m = (*run)["metrics"];
    for (const char* key : {"ate_building", "ate_map"}) {
      if (m.contains(key) && m[key].contains("rmse")) {
        row.ate_m = m[key]["rmse"];
        row.frame = std::string(key) == "ate_building" ? "building" : "map";
        break;
      }
    }
    // From the request to the end of the job, as an analyst waits for it.
    row.seconds = std::chrono::duration<double>(Clock::now() - posted).count();
    if (row.state == "done") {
      auto pts = BuildingPoints(c, row.run_id, row, gt);
      if (pts.ok()) row.building_points = std::move(*pts);
    } else {
      steps.Note(name + ": " + row.state + ": " + j["error"].dump());
    }
    rows.push_back(std::move(row));
  }

  // 5. The plots.
  steps.Begin("drawing the plots into " + out.string());
  sim::PlotOptions po;
  static constexpr std::array<std::array<uint8_t, 3>, 6> kColours = {
      {{220, 30, 30},
       {30, 120, 220},
       {20, 160, 60},
       {230, 140, 0},
       {150, 40, 200},
       {0, 170, 170}}};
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

  // 6. The table.
  steps.Begin("results");
  std::printf("\n%-28s %6s %10s %10s %10s %10s\n",
              "variant",
              "run",
              "state",
              "ATE (m)",
              "frame",
              "time (s)");
  for (const RunRow& r : rows) {
    char ate[32] = "-";
    if (r.ate_m >= 0) std::snprintf(ate, sizeof ate, "%.3f", r.ate_m);
    std::printf("%-28s %6lld %10s %10s %10s %10.1f\n",
                r.variant.c_str(),
                static_cast<long long>(r.run_id),
                r.state.c_str(),
                ate,
                r.frame.c_str(),
                r.seconds);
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
