#include "server/api/viewer_api.h"

#include <spdlog/spdlog.h>
#include <sys/stat.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>
#include <unordered_map>

#include "server/api/render.h"
#include "server/http/params.h"
#include "server/runs/export.h"
#include "server/runs/run_job.h"
#include "server/tiles/tile_http.h"
#include "slam/image_io.h"
#include "storage/run_store.h"
#include "storage/survey_store.h"

namespace rfs::server::api {
namespace {

namespace fs = std::filesystem;
using auth::TokenScope;
using tiles::AnswerNotModified;
using tiles::NotFound;
using tiles::Point;

// Bumped whenever the occupancy renderer's output changes, so that cached
// tiles (and the browsers' copies, through the ETag) are not reused across
// the change.
constexpr const char* kOccupancyRendererVersion = "occ1";
constexpr int64_t kMaxStaticBytes = 16 << 20;

std::string MediaTypeOf(const fs::path& path) {
  static const std::map<std::string, std::string> kTypes = {
      {".html", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".json", "application/json"},
      {".map", "application/json"},
      {".png", "image/png"},
      {".svg", "image/svg+xml"},
      {".ico", "image/x-icon"},
      {".txt", "text/plain; charset=utf-8"},
  };
  auto it = kTypes.find(path.extension().string());
  return it == kTypes.end() ? "application/octet-stream" : it->second;
}

// A relative asset path with nothing that could leave the web folder.
bool IsSafeAssetPath(std::string_view p) {
  if (p.empty() || p.size() > 256 || p.front() == '/') return false;
  size_t start = 0;
  while (start <= p.size()) {
    size_t end = p.find('/', start);
    if (end == std::string_view::npos) end = p.size();
    const std::string_view seg = p.substr(start, end - start);
    if (seg.empty() || seg == "." || seg == ".." || seg.front() == '.') {
      return false;
    }
    for (char c : seg) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                      (c >= '0' && c <= '9') || c == '.' || c == '_' ||
                      c == '-';
      if (!ok) return false;
    }
    start = end + 1;
  }
  return true;
}

// Ramer-Douglas-Peucker: the fewest points that keep the line within
// `tolerance_m` of every dropped one.
std::vector<Eigen::Vector2d> Simplify(const std::vector<Eigen::Vector2d>& pts,
                                      double tolerance_m) {
  if (pts.size() < 3 || tolerance_m <= 0) return pts;
  std::vector<bool> keep(pts.size(), false);
  keep.front() = keep.back() = true;
  std::vector<std::pair<size_t, size_t>> stack = {{0, pts.size() - 1}};
  while (!stack.empty()) {
    const auto [a, b] = stack.back();
    stack.pop_back();
    if (b <= a + 1) continue;
    const Eigen::Vector2d ab = pts[b] - pts[a];
    const double len = ab.norm();
    double worst = -1;
    size_t worst_i = a;
    for (size_t i = a + 1; i < b; ++i) {
      const Eigen::Vector2d ap = pts[i] - pts[a];
      const double d = len < 1e-12
                           ? ap.norm()
                           : std::abs(ab.x() * ap.y() - ab.y() * ap.x()) / len;
      if (d > worst) {
        worst = d;
        worst_i = i;
      }
    }
    if (worst > tolerance_m) {
      keep[worst_i] = true;
      stack.push_back({a, worst_i});
      stack.push_back({worst_i, b});
    }
  }
  std::vector<Eigen::Vector2d> out;
  for (size_t i = 0; i < pts.size(); ++i) {
    if (keep[i]) out.push_back(pts[i]);
  }
  return out;
}

nlohmann::json PoseJson(const Rigid2d& p) {
  return {{"x_m", p.x()}, {"y_m", p.y()}, {"theta_rad", p.theta()}};
}

// An int64 query parameter (nanosecond times need 19 digits, more than
// http::QueryInt takes); writes the 400 itself.
std::optional<int64_t> QueryTime(http::Exchange& ex,
                                 const std::string& name,
                                 int64_t fallback) {
  const auto text = ex.Query(name);
  if (!text) return fallback;
  int64_t v = 0;
  const auto [end, ec] =
      std::from_chars(text->data(), text->data() + text->size(), v);
  if (text->empty() || ec != std::errc() ||
      end != text->data() + text->size()) {
    ex.Error(400,
             http::code::kInvalidArgument,
             "query parameter '" + name + "' must be an integer (ns)",
             {{"parameter", name}});
    return std::nullopt;
  }
  return v;
}

}  // namespace

struct ViewerApi::Impl {
  DbPool& pool;
  const ViewerOptions options;
  std::shared_ptr<tiles::TileResponder> tiles;
  tiles::ObjectLru<tiles::OccupancyTileRenderer> grids{8};
  tiles::ObjectLru<RunPlacement> placements{64};

  Impl(DbPool& p, ViewerOptions o, std::shared_ptr<tiles::TileResponder> t)
      : pool(p), options(std::move(o)), tiles(std::move(t)) {}

  // --- static files -------------------------------------------------------

  void ServeFile(http::Exchange& ex, const fs::path& file, bool vendor) {
    struct stat st {};
    if (options.web_dir.empty() || ::stat(file.c_str(), &st) != 0 ||
        !S_ISREG(st.st_mode)) {
      // Where the viewer lives is the operator's business, not the client's:
      // the log says it.
      if (vendor && !fs::is_directory(options.web_dir / "vendor" / "leaflet")) {
        // Once: a client asking again and again must not fill the log.
        static std::once_flag warned;
        std::call_once(warned, [&] {
          spdlog::warn(
              "the viewer's third-party files are missing under {}/vendor "
              "(a build fetches them with npm; give --web-dir an installed "
              "viewer)",
              options.web_dir.string());
        });
        return NotFound(ex,
                        "the viewer's third-party files are not installed on "
                        "this server",
                        {{"file", file.filename().string()}});
      }
      return NotFound(ex,
                      options.web_dir.empty()
                          ? std::string("this server has no web viewer")
                          : "no file " + ex.req.path + " in the viewer");
    }
    if (st.st_size > kMaxStaticBytes) {
      return ex.StatusError(InternalError("static file too large"));
    }
    const int64_t mtime_ns =
        int64_t{st.st_mtim.tv_sec} * 1'000'000'000 + st.st_mtim.tv_nsec;
    const std::string etag = "W/\"" + std::to_string(st.st_size) + "-" +
                             std::to_string(mtime_ns) + "\"";
    // Revalidated on every use: a new build of the viewer shows at once.
    ex.res.set_header("X-Content-Type-Options", "nosniff");
    if (AnswerNotModified(ex, etag, "no-cache")) return;
    std::ifstream in(file, std::ios::binary);
    std::ostringstream body;
    body << in.rdbuf();
    if (!in.good() && !in.eof()) {
      return ex.StatusError(IoError("cannot read", file.string()));
    }
    const std::string type = MediaTypeOf(file);
    if (type.starts_with("text/html")) {
      ex.res.set_header(
          "Content-Security-Policy",
          "default-src 'self'; img-src 'self' blob: data:; style-src 'self' "
          "'unsafe-inline'; connect-src 'self'; frame-ancestors 'none'");
    }
    ex.res.status = 200;
    ex.res.set_content(body.str(), type);
  }

  void Index(http::Exchange& ex) {
    ServeFile(ex, options.web_dir / "app" / "index.html", false);
  }

  void Asset(http::Exchange& ex) {
    const std::string path = ex.PathParam(1);
    if (!IsSafeAssetPath(path)) {
      return NotFound(ex, "no file " + ex.req.path + " in the viewer");
    }
    if (path.starts_with("vendor/")) {
      return ServeFile(ex, options.web_dir / path, true);
    }
    ServeFile(ex, options.web_dir / "app" / path, false);
  }

  // --- runs: placement, tiles, GeoJSON -------------------------------------

  struct RunVersion {
    int64_t id = 0;
    std::string state;
    int64_t finished_at_ns = 0;
    std::string bundle_sha256;
    std::string survey_id;
    std::string variant;
    // Everything a run's drawing depends on: its results (replaced as a
    // whole, with a new finish time) and its survey's bundle (the ground
    // truth that places it).
    std::string Key() const {
      return std::to_string(id) + "/" + std::to_string(finished_at_ns) + "/" +
             bundle_sha256.substr(0, 16);
    }
  };

  // nullopt after writing the response (404 or an error).
  std::optional<RunVersion> FindRun(http::Exchange& ex,
                                    storage::Database& db,
                                    bool require_done) {
    const auto id = ParseNonNegative(ex.PathParam(1));
    if (!id) {
      NotFound(ex, "no run '" + ex.PathParam(1) + "'");
      return std::nullopt;
    }
    auto stmt = db.Prepare(
        "SELECT r.state, COALESCE(r.finished_at_ns, 0), s.bundle_sha256, "
        "s.survey_id, r.variant FROM runs r JOIN surveys s ON s.key = "
        "r.survey WHERE r.key = ?");
    if (!stmt.ok()) {
      ex.StatusError(stmt.status());
      return std::nullopt;
    }
    Status s = stmt->Bind(1, *id);
    auto row = s.ok() ? stmt->Step() : StatusOr<bool>(s);
    if (!row.ok()) {
      ex.StatusError(row.status());
      return std::nullopt;
    }
    if (!*row) {
      NotFound(ex, "no run " + std::to_string(*id));
      return std::nullopt;
    }
    RunVersion v;
    v.id = *id;
    v.state = std::string(stmt->ColumnText(0));
    v.finished_at_ns = stmt->ColumnInt64(1);
    v.bundle_sha256 = std::string(stmt->ColumnText(2));
    v.survey_id = std::string(stmt->ColumnText(3));
    v.variant = std::string(stmt->ColumnText(4));
    if (require_done && v.state != "done") {
      NotFound(ex,
               "run " + std::to_string(v.id) + " has no results yet (it is " +
                   v.state + ")",
               {{"state", v.state}});
      return std::nullopt;
    }
    return v;
  }

  StatusOr<std::shared_ptr<const RunPlacement>> Placement(storage::Database& db,
                                                          const RunVersion& v) {
    if (auto hit = placements.Find(v.Key())) return hit;
    storage::RunStore runs(db);
    RFS_ASSIGN_OR_RETURN(auto map_poses,
                         runs.Poses(RunId(v.id), storage::PoseFrame::kMap));
    RFS_ASSIGN_OR_RETURN(
        auto building_poses,
        runs.Poses(RunId(v.id), storage::PoseFrame::kBuilding));
    auto p = std::make_shared<RunPlacement>();
    if (!building_poses.empty()) {
      p->method = "registered";
      if (map_poses.size() >= 2) {
        auto fit = runs::AlignTrajectories(map_poses, building_poses);
        if (fit.ok()) p->building_T_map = fit->ToRigid2();
      }
    } else if (map_poses.size() >= 2) {
      storage::SurveyStore surveys(db);
      RFS_ASSIGN_OR_RETURN(auto survey, surveys.Find(SurveyId(v.survey_id)));
      std::string gt_frame = "building";
      if (survey) {
        const nlohmann::json manifest = ParseStored(survey->manifest_json);
        if (manifest.is_object() && manifest.contains("groundtruth") &&
            manifest["groundtruth"].is_object() &&
            manifest["groundtruth"].contains("frame") &&
            manifest["groundtruth"]["frame"].is_string()) {
          gt_frame = manifest["groundtruth"]["frame"].get<std::string>();
        }
      }
      std::vector<GroundTruthPose> gt;
      if (survey && gt_frame == "building") {
        RFS_RETURN_IF_ERROR(surveys.ForEach<streams::GroundTruth>(
            SurveyId(v.survey_id),
            {},
            [&gt](std::span<const GroundTruthPose> batch) {
              gt.insert(gt.end(), batch.begin(), batch.end());
              return Status::Ok();
            }));
      }
      if (gt.size() >= 2) {
        auto fit =
            runs::AlignTrajectories(map_poses, runs::GroundTruthPoses(gt));
        if (fit.ok()) {
          p->method = "aligned";
          p->building_T_map = fit->ToRigid2();
        }
      }
    }
    placements.Put(v.Key(), p);
    return std::shared_ptr<const RunPlacement>(p);
  }

  // The run's grid renderer; nullptr when the run stores no grid.
  StatusOr<std::shared_ptr<const tiles::OccupancyTileRenderer>> Grid(
      storage::Database& db, const RunVersion& v) {
    const std::string key = v.Key();
    if (auto hit = grids.Find(key)) return hit;
    storage::RunStore runs(db);
    RFS_ASSIGN_OR_RETURN(
        auto yaml, runs.FindArtifact(RunId(v.id), tiles::kGridYamlArtifact));
    RFS_ASSIGN_OR_RETURN(
        auto pgm, runs.FindArtifact(RunId(v.id), tiles::kGridImageArtifact));
    if (!yaml || !pgm) {
      return std::shared_ptr<const tiles::OccupancyTileRenderer>();
    }
    auto grid = tiles::ParseNav2Map(yaml->bytes, pgm->bytes);
    if (!grid.ok()) {
      return DataLossError(
          "run " + std::to_string(v.id) +
              "'s occupancy grid does not parse: " + grid.status().message(),
          grid.status().context());
    }
    Rigid2d building_T_frame;
    if (grid->frame == "map") {
      RFS_ASSIGN_OR_RETURN(auto placement, Placement(db, v));
      building_T_frame = placement->building_T_map;
    }
    auto renderer = std::make_shared<const tiles::OccupancyTileRenderer>(
        std::move(*grid), building_T_frame);
    grids.Put(key, renderer);
    return renderer;
  }

  // The run's version and grid renderer as the tile requests of the last
  // second saw them: a burst of tiles (a map view is 20-40 of them) costs
  // one database read. Results that a retried job replaces show within
  // kHotTtl.
  static constexpr std::chrono::milliseconds kHotTtl{1000};
  struct HotRun {
    RunVersion version;
    std::shared_ptr<const tiles::OccupancyTileRenderer> grid;
    std::chrono::steady_clock::time_point until;
  };
  std::mutex hot_mu;
  std::unordered_map<int64_t, HotRun> hot;  // Guarded by hot_mu.

  void RunTile(http::Exchange& ex) {
    const auto id = ParseNonNegative(ex.PathParam(1));
    std::optional<HotRun> run;
    if (id) {
      std::lock_guard lock(hot_mu);
      auto it = hot.find(*id);
      if (it != hot.end() &&
          it->second.until > std::chrono::steady_clock::now()) {
        run = it->second;
      }
    }
    if (!run) {
      auto lease = pool.Acquire();
      if (!lease.ok()) return ex.StatusError(lease.status());
      auto v = FindRun(ex, lease->db(), /*require_done=*/true);
      if (!v) return;
      auto grid = Grid(lease->db(), *v);
      if (!grid.ok()) return ex.StatusError(grid.status());
      if (!*grid) {
        return NotFound(ex,
                        "run " + std::to_string(v->id) + " (" + v->variant +
                            ") has no occupancy grid (artifacts " +
                            tiles::kGridImageArtifact + " and " +
                            tiles::kGridYamlArtifact + ")",
                        {{"run_id", v->id}});
      }
      run = HotRun{*v, *grid, std::chrono::steady_clock::now() + kHotTtl};
      std::lock_guard lock(hot_mu);
      if (hot.size() >= 1024) hot.clear();
      hot[v->id] = *run;
    }
    const auto key = tiles::ParseKey(ex, 2);
    if (!key) return;
    const tiles::OccupancyTileRenderer& grid = *run->grid;
    tiles->Answer(
        ex,
        std::string(kOccupancyRendererVersion) + "/run/" + run->version.Key(),
        *key,
        grid.Intersects(*key),
        [&] { return grid.Render(*key); });
  }

  void RunGeoJson(http::Exchange& ex) {
    const auto tolerance = http::QueryInt(ex, "tolerance_mm", 10, 0, 1000);
    if (!tolerance) return;
    auto lease = pool.Acquire();
    if (!lease.ok()) return ex.StatusError(lease.status());
    auto v = FindRun(ex, lease->db(), /*require_done=*/true);
    if (!v) return;
    auto placement = Placement(lease->db(), *v);
    if (!placement.ok()) return ex.StatusError(placement.status());
    storage::RunStore runs(lease->db());
    const bool registered = (*placement)->method == "registered";
    auto poses = runs.Poses(
        RunId(v->id),
        registered ? storage::PoseFrame::kBuilding : storage::PoseFrame::kMap);
    if (!poses.ok()) return ex.StatusError(poses.status());
    if (poses->empty()) {
      return NotFound(ex,
                      "run " + std::to_string(v->id) + " has no trajectory");
    }
    std::vector<Eigen::Vector2d> pts;
    pts.reserve(poses->size());
    const Rigid2d& b_T_m = (*placement)->building_T_map;
    for (const auto& p : *poses) {
      const Eigen::Vector2d xy = p.frame_T_base.translation().head<2>();
      pts.push_back(registered ? xy : b_T_m * xy);
    }
    const auto simple = Simplify(pts, *tolerance / 1000.0);
    nlohmann::json coords = nlohmann::json::array();
    for (const auto& p : simple) coords.push_back(Point(p.x(), p.y()));
    auto to_building = [&](const storage::RunPose& p) {
      const Rigid2d pose = p.frame_T_base.ToRigid2();
      return registered ? pose : b_T_m * pose;
    };
    nlohmann::json props = {
        {"kind", "trajectory"},
        {"run_id", v->id},
        {"survey_id", v->survey_id},
        {"variant", v->variant},
        {"placement", (*placement)->method},
        {"building_T_map", PoseJson(b_T_m)},
        {"poses", poses->size()},
        {"points", simple.size()},
        {"tolerance_m", *tolerance / 1000.0},
        {"start_t_ns", poses->front().t.ns()},
        {"end_t_ns", poses->back().t.ns()},
        {"start", PoseJson(to_building(poses->front()))},
        {"end", PoseJson(to_building(poses->back()))},
    };
    ex.Json(
        200,
        {{"type", "FeatureCollection"},
         {"frame", "building"},
         {"features",
          nlohmann::json::array(
              {{{"type", "Feature"},
                {"geometry", {{"type", "LineString"}, {"coordinates", coords}}},
                {"properties", props}}})}});
  }

  // --- surveys: landmarks, frames, WiFi --------------------------------------

  std::optional<int64_t> SurveyKey(http::Exchange& ex, storage::Database& db) {
    const std::string id = ex.PathParam(1);
    auto stmt = db.Prepare("SELECT key FROM surveys WHERE survey_id = ?");
    if (!stmt.ok()) {
      ex.StatusError(stmt.status());
      return std::nullopt;
    }
    Status s = stmt->Bind(1, id);
    auto row = s.ok() ? stmt->Step() : StatusOr<bool>(s);
    if (!row.ok()) {
      ex.StatusError(row.status());
      return std::nullopt;
    }
    if (!*row) {
      NotFound(ex, "no survey '" + id + "'");
      return std::nullopt;
    }
    return stmt->ColumnInt64(0);
  }

  void Landmarks(http::Exchange& ex) {
    const std::string id = ex.PathParam(1);
    auto lease = pool.Acquire();
    if (!lease.ok()) return ex.StatusError(lease.status());
    auto landmarks = storage::SurveyStore(lease->db()).Landmarks(SurveyId(id));
    if (!landmarks.ok() && landmarks.status().code() == StatusCode::kNotFound) {
      return NotFound(ex, "no survey '" + id + "'");
    }
    if (!landmarks.ok()) return ex.StatusError(landmarks.status());
    nlohmann::json features = nlohmann::json::array();
    for (const auto& l : *landmarks) {
      features.push_back(
          {{"type", "Feature"},
           {"geometry",
            {{"type", "Point"}, {"coordinates", Point(l.x_m, l.y_m)}}},
           {"properties",
            {{"kind", "landmark"},
             {"id", l.id.value()},
             {"text", l.text},
             {"theta_rad", l.theta_rad},
             {"size_m",
              l.size_m ? nlohmann::json(*l.size_m) : nlohmann::json()}}}});
    }
    ex.Json(200,
            {{"type", "FeatureCollection"},
             {"frame", "building"},
             {"survey_id", id},
             {"features", features}});
  }

  void Frames(http::Exchange& ex) {
    const auto paging = http::QueryPaging(ex);
    if (!paging) return;
    const auto step = http::QueryInt(ex, "step", 1, 1, 1'000'000);
    if (!step) return;
    auto lease = pool.Acquire();
    if (!lease.ok()) return ex.StatusError(lease.status());
    const auto key = SurveyKey(ex, lease->db());
    if (!key) return;
    auto stmt = lease->db().Prepare(
        "SELECT idx, t_ns, rgb_name FROM frames WHERE survey = ? AND idx % ? "
        "= 0 ORDER BY idx LIMIT ? OFFSET ?");
    if (!stmt.ok()) return ex.StatusError(stmt.status());
    if (Status s = stmt->BindAll(*key, *step, paging->limit, paging->offset);
        !s.ok()) {
      return ex.StatusError(s);
    }
    auto total =
        lease->db().Prepare("SELECT COUNT(*) FROM frames WHERE survey = ?");
    if (!total.ok()) return ex.StatusError(total.status());
    const std::string id = ex.PathParam(1);
    nlohmann::json items = nlohmann::json::array();
    while (true) {
      auto row = stmt->Step();
      if (!row.ok()) return ex.StatusError(row.status());
      if (!*row) break;
      const int64_t idx = stmt->ColumnInt64(0);
      items.push_back({{"index", idx},
                       {"t_ns", stmt->ColumnInt64(1)},
                       {"rgb_name", std::string(stmt->ColumnText(2))},
                       {"rgb_url",
                        "/api/v1/surveys/" + id + "/frames/" +
                            std::to_string(idx) + "/rgb"}});
    }
    if (Status s = total->Bind(1, *key); !s.ok()) return ex.StatusError(s);
    auto counted = total->Step();
    if (!counted.ok()) return ex.StatusError(counted.status());
    ex.Json(200,
            {{"survey_id", id},
             {"frames", items},
             {"total", total->ColumnInt64(0)},
             {"step", *step},
             {"limit", paging->limit},
             {"offset", paging->offset}});
  }

  void FrameRgb(http::Exchange& ex) {
    const auto index = ParseNonNegative(ex.PathParam(2));
    const auto width = http::QueryInt(ex, "width", 0, 0, 4096);
    if (!width) return;
    if (*width != 0 && *width < 16) {
      return ex.Error(400,
                      http::code::kInvalidArgument,
                      "'width' must be 0 (full size) or from 16 to 4096",
                      {{"parameter", "width"}});
    }
    auto lease = pool.Acquire();
    if (!lease.ok()) return ex.StatusError(lease.status());
    const auto key = SurveyKey(ex, lease->db());
    if (!key) return;
    const std::string id = ex.PathParam(1);
    if (!index) {
      return NotFound(
          ex, "survey '" + id + "' has no frame '" + ex.PathParam(2) + "'");
    }
    auto stmt = lease->db().Prepare(
        "SELECT rgb_sha256, rgb_name FROM frames WHERE survey = ? AND idx = ?");
    if (!stmt.ok()) return ex.StatusError(stmt.status());
    if (Status s = stmt->BindAll(*key, *index); !s.ok()) {
      return ex.StatusError(s);
    }
    auto row = stmt->Step();
    if (!row.ok()) return ex.StatusError(row.status());
    if (!*row) {
      return NotFound(
          ex,
          "survey '" + id + "' has no frame " + std::to_string(*index),
          {{"index", *index}});
    }
    const std::string sha(stmt->ColumnText(0));
    const fs::path name(std::string(stmt->ColumnText(1)));
    // Content-addressed: the hash (and the width) names the bytes.
    const std::string etag =
        "\"" + sha.substr(0, 32) +
        (*width != 0 ? "-w" + std::to_string(*width) : std::string()) + "\"";
    if (AnswerNotModified(ex, etag, "private, max-age=86400")) return;
    auto bytes = lease->dir().frames().Get(sha);
    if (!bytes.ok()) return ex.StatusError(bytes.status());
    std::string ext = name.extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(c));
    const std::string type = ext == ".png" ? "image/png"
                                           : (ext == ".jpg" || ext == ".jpeg"
                                                  ? "image/jpeg"
                                                  : "application/octet-stream");
    if (*width == 0) {
      ex.res.status = 200;
      ex.res.set_content(std::move(*bytes), type);
      return;
    }
    auto image = slam::DecodeRgb(std::span<const uint8_t>(
        reinterpret_cast<const uint8_t*>(bytes->data()), bytes->size()));
    if (!image.ok()) {
      return ex.StatusError(
          DataLossError("frame " + std::to_string(*index) +
                            " does not decode: " + image.status().message(),
                        name.string()));
    }
    auto small = Downscale(*image, static_cast<int>(*width));
    auto jpg = slam::EncodeJpeg(small, 80);
    if (!jpg.ok()) return ex.StatusError(jpg.status());
    ex.res.status = 200;
    ex.res.set_content(std::string(jpg->begin(), jpg->end()), "image/jpeg");
  }

  // Area average down to `width` (never up).
  static RgbImage Downscale(const RgbImage& in, int width) {
    if (width >= in.width_px) return in;
    RgbImage out;
    out.width_px = width;
    out.height_px =
        std::max(1,
                 static_cast<int>(std::lround(
                     static_cast<double>(in.height_px) * width / in.width_px)));
    out.bgr.resize(static_cast<size_t>(out.width_px) * out.height_px * 3);
    for (int y = 0; y < out.height_px; ++y) {
      const int y0 = y * in.height_px / out.height_px;
      const int y1 = std::max(y0 + 1, (y + 1) * in.height_px / out.height_px);
      for (int x = 0; x < out.width_px; ++x) {
        const int x0 = x * in.width_px / out.width_px;
        const int x1 = std::max(x0 + 1, (x + 1) * in.width_px / out.width_px);
        int sum[3] = {0, 0, 0};
        for (int yy = y0; yy < y1; ++yy) {
          for (int xx = x0; xx < x1; ++xx) {
            const uint8_t* p = in.at(xx, yy);
            sum[0] += p[0];
            sum[1] += p[1];
            sum[2] += p[2];
          }
        }
        const int n = (y1 - y0) * (x1 - x0);
        uint8_t* d = out.at(x, y);
        for (int c = 0; c < 3; ++c) d[c] = static_cast<uint8_t>(sum[c] / n);
      }
    }
    return out;
  }

  void Wifi(http::Exchange& ex) {
    const auto limit = http::QueryInt(ex, "limit", 200, 1, 5000);
    if (!limit) return;
    storage::TimeRange range;
    const auto from = QueryTime(ex, "from_ns", range.from.ns());
    if (!from) return;
    const auto to = QueryTime(ex, "to_ns", range.to.ns());
    if (!to) return;
    if (*from > *to) {
      return ex.Error(400,
                      http::code::kInvalidArgument,
                      "'from_ns' must not be after 'to_ns'",
                      {{"parameter", "from_ns"}});
    }
    range.from = Time::FromNs(*from);
    range.to = Time::FromNs(*to);
    const std::string id = ex.PathParam(1);
    auto lease = pool.Acquire();
    if (!lease.ok()) return ex.StatusError(lease.status());
    nlohmann::json scans = nlohmann::json::array();
    bool truncated = false;
    Status s = storage::SurveyStore(lease->db())
                   .ForEach<streams::Wifi>(
                       SurveyId(id),
                       range,
                       [&](std::span<const WifiScan> batch) {
                         for (const WifiScan& scan : batch) {
                           if (static_cast<int64_t>(scans.size()) >= *limit) {
                             truncated = true;
                             return CancelledError("limit");
                           }
                           nlohmann::json readings = nlohmann::json::array();
                           for (const auto& r : scan.readings) {
                             readings.push_back(
                                 {{"bssid", r.bssid.ToString()},
                                  {"ssid", r.ssid},
                                  {"freq_mhz", r.freq_mhz},
                                  {"rssi_dbm", r.rssi_dbm},
                                  {"noise_dbm",
                                   r.noise_dbm ? nlohmann::json(*r.noise_dbm)
                                               : nlohmann::json()}});
                           }
                           scans.push_back(
                               {{"t_ns", scan.t.ns()}, {"readings", readings}});
                         }
                         return Status::Ok();
                       },
                       256);
    if (!s.ok() && !truncated) {
      if (s.code() == StatusCode::kNotFound) {
        return NotFound(ex, "no survey '" + id + "'");
      }
      return ex.StatusError(s);
    }
    ex.Json(200,
            {{"survey_id", id},
             {"scans", scans},
             {"limit", *limit},
             {"truncated", truncated}});
  }

  void TilesInfo(http::Exchange& ex) {
    nlohmann::json zooms = nlohmann::json::array();
    for (int z = tiles::kMinZoom; z <= tiles::kMaxZoom; ++z) {
      zooms.push_back(
          {{"z", z},
           {"metres_per_pixel", tiles::MetresPerPixel(z)},
           {"tile_span_m", tiles::kTileSizePx * tiles::MetresPerPixel(z)}});
    }
    ex.Json(200,
            {{"tile_size_px", tiles::kTileSizePx},
             {"min_zoom", tiles::kMinZoom},
             {"max_zoom", tiles::kMaxZoom},
             {"half_extent_m", tiles::kHalfExtentM},
             {"frame", "building"},
             {"crs",
              "Leaflet CRS.Simple: lat = building y, lng = building x (m); "
              "tile (z, x, y) spans x in [x, x+1) and y in (-(y+1), -y] "
              "times tile_span_m"},
             {"zooms", zooms},
             {"heatmap_legend", tiles::LegendJson(options.heatmap)}});
  }
};

ViewerApi::ViewerApi(DbPool& pool,
                     ViewerOptions options,
                     std::shared_ptr<tiles::TileResponder> tiles)
    : impl_(
          std::make_unique<Impl>(pool, std::move(options), std::move(tiles))) {}

ViewerApi::~ViewerApi() = default;

tiles::TileCacheStats ViewerApi::tile_cache_stats() const {
  return impl_->tiles->stats();
}

void ViewerApi::AddRoutes(http::HttpServer& server) {
  const auth::ScopeSet analyst{TokenScope::kAnalyst};
  Impl* impl = impl_.get();
  auto h = [impl](void (Impl::*f)(http::Exchange&)) {
    return [impl, f](http::Exchange& ex) { (impl->*f)(ex); };
  };
  auto add = [&](const char* method,
                 const char* path,
                 const auth::ScopeSet& scopes,
                 void (Impl::*f)(http::Exchange&)) {
    server.Add({method, path, scopes, h(f), nullptr});
  };
  http::Route index{"GET", "/", {}, h(&Impl::Index), nullptr};
  index.public_access = true;
  server.Add(std::move(index));
  http::Route assets{"GET", "/web/{path}", {}, h(&Impl::Asset), nullptr};
  assets.public_access = true;
  assets.rest_of_path = true;
  server.Add(std::move(assets));
  add("GET", "/api/v1/tiles", analyst, &Impl::TilesInfo);
  add("GET",
      "/api/v1/runs/{id}/tiles/{z}/{x}/{y}.png",
      analyst,
      &Impl::RunTile);
  add("GET",
      "/api/v1/runs/{id}/trajectory.geojson",
      analyst,
      &Impl::RunGeoJson);
  add("GET",
      "/api/v1/surveys/{id}/landmarks.geojson",
      analyst,
      &Impl::Landmarks);
  add("GET", "/api/v1/surveys/{id}/frames", analyst, &Impl::Frames);
  add("GET",
      "/api/v1/surveys/{id}/frames/{index}/rgb",
      analyst,
      &Impl::FrameRgb);
  add("GET", "/api/v1/surveys/{id}/wifi", analyst, &Impl::Wifi);
}

}  // namespace rfs::server::api
