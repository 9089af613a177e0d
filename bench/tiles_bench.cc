// Tiles: milliseconds to render and encode an occupancy tile of
// the simulated office floor (a 60 x 32 m grid of 5 cm cells) and an AP
// heatmap tile, cold over HTTP (a fresh server, an empty cache: every tile
// rendered) and cached (wrk, 50 connections, one tile from the memory cache);
// in process also the CPU time a tile costs and its PNG size.
//   rfs_tiles_bench [WORK_DIR] [SECONDS] [CONNECTIONS]
// Targets: cold occupancy tiles under 20 ms, cached tiles p99 under 5 ms.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "bench/wrk.h"
#include "server/auth/auth.h"
#include "server/http/httplib_include.h"
#include "server/server.h"
#include "server/tiles/heatmap_tiles.h"
#include "server/tiles/occupancy_tiles.h"
#include "server/tiles/png.h"
#include "server/tiles/testing/floor_plan.h"
#include "server/tiles/tile_http.h"
#include "sim/world.h"
#include "storage/data_dir.h"
#include "storage/run_store.h"
#include "storage/survey_store.h"

namespace {

namespace fs = std::filesystem;
namespace tiles = rfs::server::tiles;
using rfs::bench::Emit;
using Clock = std::chrono::steady_clock;

double Ms(Clock::duration d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return -1;
  std::sort(v.begin(), v.end());
  const size_t i =
      std::min(v.size() - 1, static_cast<size_t>(std::ceil(p * v.size())) - 1);
  return v[i];
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? -1 : s / v.size();
}

// What rendering and encoding tiles cost: wall time (the targets), this
// thread's CPU time (what the shared machine's load does not move) and the
// PNG bytes a client fetches.
struct TileCosts {
  std::vector<double> wall_ms, cpu_ms, encode_cpu_ms;
  size_t png_bytes = 0;

  template <typename Renderer>
  void Measure(const Renderer& r, const tiles::TileKey& k) {
    const auto t0 = Clock::now();
    const double cpu0 = rfs::bench::ThreadCpuSeconds();
    const tiles::RgbaImage image = r.Render(k);
    const double cpu1 = rfs::bench::ThreadCpuSeconds();
    auto png = tiles::EncodePng(image, tiles::kTilePngLevel);
    const double cpu2 = rfs::bench::ThreadCpuSeconds();
    wall_ms.push_back(Ms(Clock::now() - t0));
    cpu_ms.push_back((cpu2 - cpu0) * 1e3);
    encode_cpu_ms.push_back((cpu2 - cpu1) * 1e3);
    png_bytes += png.ok() ? png->size() : 0;
  }

  // The CPU and size rows, named `what`_...
  void EmitCpuAndSize(const std::string& what) const {
    Emit({"tiles", what + "_cpu_mean", Mean(cpu_ms), "ms", "", -1, ""});
    Emit({"tiles",
          what + "_encode_cpu_mean",
          Mean(encode_cpu_ms),
          "ms",
          "",
          -1,
          ""});
    Emit({"tiles",
          what + "_png_mean",
          static_cast<double>(png_bytes) / cpu_ms.size(),
          "bytes",
          "",
          -1,
          ""});
  }
};

// Every tile of zoom z that intersects the renderer's bounds.
template <typename Renderer>
std::vector<tiles::TileKey> TilesOver(const Renderer& r,
                                      const tiles::TileBounds& b,
                                      int z) {
  const double span = tiles::kTileSizePx * tiles::MetresPerPixel(z);
  std::vector<tiles::TileKey> out;
  for (int64_t x = static_cast<int64_t>(std::floor(b.min_x_m / span));
       x * span < b.max_x_m;
       ++x) {
    for (int64_t y = static_cast<int64_t>(std::floor(-b.max_y_m / span));
         - y * span > b.min_y_m;
         ++y) {
      const tiles::TileKey k{z, x, y};
      if (r.Intersects(k)) out.push_back(k);
    }
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path work = argc > 1
                            ? fs::path(argv[1])
                            : fs::temp_directory_path() / "rfs-tiles-bench";
  const int seconds = argc > 2 ? std::atoi(argv[2]) : 20;
  const int connections = argc > 3 ? std::atoi(argv[3]) : 50;
  fs::remove_all(work);
  fs::create_directories(work);

  auto world = rfs::sim::MakeWorld("office");
  if (!world.ok()) return 1;
  const tiles::OccupancyGrid grid = tiles::testing::FloorPlanGrid(*world);
  std::fprintf(stderr,
               "tiles_bench: office floor plan %d x %d cells of %.2f m\n",
               grid.width,
               grid.height,
               grid.resolution_m);

  // In-process render + encode, every tile over the floor at zooms 2-7.
  {
    const tiles::OccupancyTileRenderer r(grid, rfs::Rigid2d());
    TileCosts costs;
    for (int z = 2; z <= 7; ++z) {
      for (const auto& k : TilesOver(r, r.bounds(), z)) costs.Measure(r, k);
    }
    const std::vector<double>& ms = costs.wall_ms;
    std::fprintf(stderr,
                 "tiles_bench: %zu occupancy tiles, %.1f KB each\n",
                 ms.size(),
                 costs.png_bytes / 1024.0 / ms.size());
    Emit({"tiles", "occupancy_render_mean", Mean(ms), "ms", "", -1, ""});
    const double p99 = Percentile(ms, 0.99);
    Emit({"tiles", "occupancy_render_p99", p99, "ms", "< 20", p99 < 20, ""});
    costs.EmitCpuAndSize("occupancy");
  }
  {
    // A fingerprint map's sites every 2 m along the corridors.
    std::vector<tiles::ApSite> sites;
    std::mt19937 rng(1);
    std::normal_distribution<double> noise(0, 3);
    for (const auto& p : world->robot_route_m)
      sites.push_back({p.x(), p.y(), 0});
    std::vector<tiles::ApSite> dense;
    for (size_t i = 0; i + 1 < sites.size(); ++i) {
      const Eigen::Vector2d a(sites[i].x_m, sites[i].y_m);
      const Eigen::Vector2d b(sites[i + 1].x_m, sites[i + 1].y_m);
      const int n = std::max(1, static_cast<int>((b - a).norm() / 2));
      for (int k = 0; k < n; ++k) {
        const Eigen::Vector2d p = a + (b - a) * (double(k) / n);
        dense.push_back(
            {p.x(), p.y(), -40 - 2.0 * (p - a).norm() + noise(rng)});
      }
    }
    const tiles::HeatmapTileRenderer r(dense, tiles::HeatmapOptions());
    tiles::TileBounds b{1e300, -1e300, 1e300, -1e300};
    for (const auto& s : dense) {
      b.min_x_m = std::min(b.min_x_m, s.x_m - 3);
      b.max_x_m = std::max(b.max_x_m, s.x_m + 3);
      b.min_y_m = std::min(b.min_y_m, s.y_m - 3);
      b.max_y_m = std::max(b.max_y_m, s.y_m + 3);
    }
    TileCosts costs;
    for (int z = 2; z <= 6; ++z) {
      for (const auto& k : TilesOver(r, b, z)) costs.Measure(r, k);
    }
    const std::vector<double>& ms = costs.wall_ms;
    std::fprintf(stderr,
                 "tiles_bench: %zu heatmap tiles over %zu sites\n",
                 ms.size(),
                 dense.size());
    Emit({"tiles", "heatmap_render_mean", Mean(ms), "ms", "", -1, ""});
    Emit({"tiles",
          "heatmap_render_p99",
          Percentile(ms, 0.99),
          "ms",
          "",
          -1,
          ""});
    costs.EmitCpuAndSize("heatmap");
  }

  // Over HTTP: a data directory with one survey and a run holding the grid.
  const fs::path data = work / "data";
  std::string token;
  int64_t run_id = 0;
  {
    auto dir = rfs::storage::DataDir::Open(data, true);
    if (!dir.ok()) return 1;
    auto t = rfs::server::auth::CreateToken(
        dir->db(), "bench", rfs::storage::TokenScope::kAnalyst);
    if (!t.ok()) return 1;
    token = t->secret;
    auto tx = rfs::storage::Transaction::Begin(
        dir->db(), rfs::storage::Transaction::Mode::kImmediate);
    if (!tx.ok()) return 1;
    rfs::storage::SurveyRecord s;
    s.id = rfs::SurveyId("tiles-bench");
    s.bundle_sha256 = std::string(64, 'a');
    s.manifest_json = "{}";
    auto key = rfs::storage::SurveyStore(dir->db()).InsertSurvey(s);
    if (!key.ok()) return 1;
    rfs::storage::RunStore runs(dir->db());
    rfs::storage::NewRun n;
    n.survey_id = s.id;
    n.variant = "floor-plan";
    n.spec_json = "{}";
    auto id = runs.Insert(n, rfs::Time::FromNs(1));
    if (!id.ok()) return 1;
    rfs::storage::RunResults res;
    res.map_poses = {{rfs::Time::FromNs(1), rfs::Rigid3d(), ""},
                     {rfs::Time::FromNs(2), rfs::Rigid3d(), ""}};
    res.building_poses = res.map_poses;
    const auto files = tiles::FormatNav2Map(grid);
    res.artifacts = {{"map.yaml", "application/yaml", files.yaml},
                     {"map.pgm", "image/x-portable-graymap", files.pgm}};
    if (!runs.SaveResults(*id, res, rfs::Time::FromNs(3)).ok()) return 1;
    if (!tx->Commit().ok()) return 1;
    run_id = id->value();
  }
  rfs::server::ServerOptions o;
  o.store.data = data;
  o.http.port = 0;
  o.access_log = (work / "access.log").string();
  o.job_workers = 0;
  auto server = rfs::server::Server::Create(o);
  if (!server.ok() || !(*server)->Start().ok()) {
    std::fprintf(stderr, "tiles_bench: cannot start the server\n");
    return 1;
  }
  const std::string base = "/api/v1/runs/" + std::to_string(run_id) + "/tiles/";
  {
    // Cold: distinct tiles, one client, each rendered on first request.
    httplib::Client c((*server)->url());
    c.set_bearer_token_auth(token);
    const tiles::OccupancyTileRenderer r(grid, rfs::Rigid2d());
    std::vector<double> ms;
    for (int z = 3; z <= 7; ++z) {
      for (const auto& k : TilesOver(r, r.bounds(), z)) {
        const std::string path = base + std::to_string(k.z) + "/" +
                                 std::to_string(k.x) + "/" +
                                 std::to_string(k.y) + ".png";
        const auto t0 = Clock::now();
        auto res = c.Get(path);
        ms.push_back(Ms(Clock::now() - t0));
        if (!res || res->status != 200) {
          std::fprintf(stderr, "tiles_bench: %s failed\n", path.c_str());
          return 1;
        }
      }
    }
    std::fprintf(stderr, "tiles_bench: %zu cold tiles over HTTP\n", ms.size());
    Emit({"tiles", "http_cold_mean", Mean(ms), "ms", "", -1, ""});
    const double p99 = Percentile(ms, 0.99);
    Emit({"tiles", "http_cold_p99", p99, "ms", "< 20", p99 < 20, ""});
  }
  const std::string cached = base + "5/0/-1.png";
  std::fprintf(stderr,
               "tiles_bench: wrk %d connections, %d s on %s\n",
               connections,
               seconds,
               cached.c_str());
  const rfs::bench::WrkResult w = rfs::bench::RunWrk(
      (*server)->url() + cached, token, seconds, connections);
  if (w.requests_per_s < 0 || w.p99_ms < 0) {
    std::fprintf(stderr, "tiles_bench: cannot read wrk:\n%s\n", w.text.c_str());
    return 1;
  }
  std::fprintf(stderr, "%s", w.text.c_str());
  // The same server's cheapest route right after, under the same load: how
  // much of the latency is the machine's.
  const rfs::bench::WrkResult health = rfs::bench::RunWrk(
      (*server)->url() + "/api/v1/health", token, seconds, connections);
  std::fprintf(stderr, "%s", health.text.c_str());
  auto peer = [](double v, const char* unit) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "health %.4g %s", v, unit);
    return std::string(buf);
  };
  Emit({"tiles",
        "http_cached_requests_per_s",
        w.requests_per_s,
        "req/s",
        "",
        -1,
        peer(health.requests_per_s, "req/s")});
  Emit({"tiles",
        "http_cached_p50",
        w.p50_ms,
        "ms",
        "",
        -1,
        peer(health.p50_ms, "ms")});
  Emit({"tiles",
        "http_cached_p99",
        w.p99_ms,
        "ms",
        "< 5",
        w.p99_ms < 5,
        peer(health.p99_ms, "ms")});
  (*server)->Shutdown(std::chrono::seconds(10));
  if (std::getenv("RFS_BENCH_KEEP") == nullptr) fs::remove_all(work);
  return 0;
}
