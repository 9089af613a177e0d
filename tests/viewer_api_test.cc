// The viewer's routes through the real server on a loopback port: occupancy
// tiles of a stored grid (pixels, transparency, 400s, ETag/304, cache
// hits), GeoJSON overlays, frame images, WiFi scans, the fingerprint and
// locate routes with and without a source, and the public viewer files.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>

#include "server/fingerprints/locator.h"
#include "server/runs/export.h"
#include "server/tiles/heatmap_tiles.h"
#include "server/tiles/occupancy_tiles.h"
#include "server/tiles/png.h"
#include "sim/rgbd_renderer.h"
#include "sim/simulator.h"
#include "slam/image_io.h"
#include "storage/data_dir.h"
#include "storage/run_store.h"
#include "storage/survey_store.h"
#include "tests/testing/server_fixture.h"

namespace rfs {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
namespace tiles = server::tiles;
using testing::Body;
using testing::ErrorCode;
using testing::TestServer;

// A 6-second survey of the simulator's loop world with real JPEG frames,
// landmarks, WiFi and ground truth in the building frame.
const std::filesystem::path& SimBundle() {
  static rfs::testing::TempDir* dir = new rfs::testing::TempDir;
  static const std::filesystem::path path = [] {
    sim::SimulationOptions o;
    o.world = "loop";
    o.duration_s = 6;
    o.frame_rate_hz = 2;
    o.rgbd.rgb = sim::ScaleCamera(o.rgbd.rgb, 160, 120);
    o.rgbd.depth = sim::ScaleCamera(o.rgbd.depth, 160, 120);
    o.rgbd.wall_texels_per_m = 40;
    const auto p = dir->path() / "loop.tar";
    auto r = sim::Simulate(o, p);
    EXPECT_TRUE(r.ok()) << r.status();
    return p;
  }();
  return path;
}

// The grid of the tiles unit test: 32 x 16 cells of 1/16 m, corner at (1, 2)
// of its frame, free, with cell (3, 5) occupied and cell (10, 0) unknown.
tiles::OccupancyGrid Grid(const std::string& frame) {
  tiles::OccupancyGrid g;
  g.width = 32;
  g.height = 16;
  g.resolution_m = 1.0 / 16;
  g.frame_T_origin = Rigid2d(1.0, 2.0, 0.0);
  g.frame = frame;
  g.cells.assign(32 * 16, 0);
  g.cells[5 * 32 + 3] = 100;
  g.cells[10] = -1;
  return g;
}

class ViewerApiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto id = testing::DirectIngest(SimBundle(), server_->data_dir());
    ASSERT_TRUE(id.ok()) << id.status();
    survey_ = id->value();
  }

  // Stores a finished run with `map_poses` (and optionally a grid) as a SLAM
  // variant would; returns its id.
  int64_t StoreRun(const std::vector<storage::RunPose>& map_poses,
                   const std::optional<tiles::OccupancyGrid>& grid,
                   const std::vector<storage::RunPose>& building_poses = {}) {
    auto dir = storage::DataDir::Open(server_->data_dir(), false);
    EXPECT_TRUE(dir.ok());
    storage::RunStore store(dir->db());
    storage::NewRun n;
    n.survey_id = SurveyId(survey_);
    n.variant = "test-grid";
    n.spec_json = R"({"variant":"test-grid","options":{},"seed":0})";
    auto id = store.Insert(n, Time::FromNs(1));
    EXPECT_TRUE(id.ok()) << id.status();
    storage::RunResults r;
    r.map_poses = map_poses;
    r.building_poses = building_poses;
    if (grid) {
      const auto files = tiles::FormatNav2Map(*grid);
      r.artifacts.push_back({"map.yaml", "application/yaml", files.yaml});
      r.artifacts.push_back({"map.pgm", "image/x-portable-graymap", files.pgm});
    }
    auto tx = storage::Transaction::Begin(
        dir->db(), storage::Transaction::Mode::kImmediate);
    EXPECT_TRUE(tx.ok());
    EXPECT_TRUE(store.SaveResults(*id, r, Time::FromNs(2 + next_++)).ok());
    EXPECT_TRUE(tx->Commit().ok());
    return id->value();
  }

  std::vector<storage::RunPose> GroundTruth() {
    auto dir = storage::DataDir::Open(server_->data_dir(), false);
    std::vector<GroundTruthPose> gt;
    EXPECT_TRUE(storage::SurveyStore(dir->db())
                    .ForEach<streams::GroundTruth>(
                        SurveyId(survey_),
                        {},
                        [&](std::span<const GroundTruthPose> b) {
                          gt.insert(gt.end(), b.begin(), b.end());
                          return Status::Ok();
                        })
                    .ok());
    return server::runs::GroundTruthPoses(gt);
  }

  httplib::Result Get(const std::string& path,
                      const httplib::Headers& headers = {}) {
    return client_->Get(path, headers);
  }

  tiles::RgbaImage Tile(const httplib::Result& res) {
    EXPECT_TRUE(res);
    if (!res) return {};
    EXPECT_EQ(res->status, 200) << res->body;
    EXPECT_EQ(res->get_header_value("Content-Type"), "image/png");
    auto img = tiles::DecodePng(res->body);
    EXPECT_TRUE(img.ok()) << img.status();
    return img.ok() ? *img : tiles::RgbaImage();
  }

  std::unique_ptr<TestServer> server_ = std::make_unique<TestServer>();
  std::unique_ptr<httplib::Client> client_ =
      server_->Client(server_->tokens().analyst);
  std::string survey_;
  int next_ = 0;
};

std::array<uint8_t, 4> Pixel(const tiles::RgbaImage& img, int x, int y) {
  const uint8_t* p = img.at(x, y);
  return {p[0], p[1], p[2], p[3]};
}

TEST_F(ViewerApiTest, OccupancyTilesShowTheStoredGrid) {
  const auto gt = GroundTruth();
  ASSERT_GT(gt.size(), 10u);
  const int64_t run = StoreRun(gt, Grid("building"));
  const std::string base = "/api/v1/runs/" + std::to_string(run) + "/tiles/";

  // Zoom 4: cell (i, j) is pixel (16 + i, 223 - j) of tile (0, -1).
  auto res = Get(base + "4/0/-1.png");
  const tiles::RgbaImage img = Tile(res);
  ASSERT_EQ(img.width, 256);
  EXPECT_EQ(Pixel(img, 16 + 3, 223 - 5),
            (std::array<uint8_t, 4>{20, 20, 20, 255}));
  EXPECT_EQ(Pixel(img, 16 + 4, 223 - 5),
            (std::array<uint8_t, 4>{255, 255, 255, 255}));
  EXPECT_EQ(Pixel(img, 16 + 10, 223)[3], 0);  // Unknown.
  EXPECT_EQ(Pixel(img, 15, 223)[3], 0);       // Outside.
  const std::string etag = res->get_header_value("ETag");
  EXPECT_THAT(etag, ::testing::MatchesRegex("\"[0-9a-f]{32}\""));
  EXPECT_EQ(res->get_header_value("Cache-Control"), "private, no-cache");

  // Zoom 5: the same cell is 2 x 2 pixels.
  const tiles::RgbaImage z5 = Tile(Get(base + "5/0/-1.png"));
  EXPECT_EQ(Pixel(z5, 38, 180)[0], 20);
  EXPECT_EQ(Pixel(z5, 39, 181)[0], 20);
  EXPECT_EQ(Pixel(z5, 40, 180)[0], 255);

  // A cached tile: the same bytes and ETag; revalidation is a 304.
  auto again = Get(base + "4/0/-1.png");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->body, res->body);
  EXPECT_EQ(again->get_header_value("ETag"), etag);
  auto not_modified = Get(base + "4/0/-1.png", {{"If-None-Match", etag}});
  ASSERT_TRUE(not_modified);
  EXPECT_EQ(not_modified->status, 304);
  EXPECT_TRUE(not_modified->body.empty());
  EXPECT_EQ(not_modified->get_header_value("ETag"), etag);
  auto other = Get(base + "4/0/-1.png", {{"If-None-Match", "\"abc\""}});
  ASSERT_TRUE(other);
  EXPECT_EQ(other->status, 200);
  // It went to disk too.
  int files = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(
           server_->data_dir() / "cache" / "tiles")) {
    files += e.is_regular_file() && e.path().extension() == ".png";
  }
  EXPECT_GE(files, 2);

  // Off the grid: a transparent tile, not an error.
  const tiles::RgbaImage off = Tile(Get(base + "4/5/5.png"));
  ASSERT_EQ(off.width, 256);
  EXPECT_TRUE(std::all_of(
      off.pixels.begin(), off.pixels.end(), [](uint8_t v) { return v == 0; }));

  // Bad z/x/y: 400 with a JSON error naming the parameter.
  for (const auto& [path, param] :
       std::vector<std::pair<std::string, std::string>>{{"13/0/0.png", "z"},
                                                        {"x/0/0.png", "z"},
                                                        {"4/abc/0.png", "x"},
                                                        {"4/0/1.5.png", "y"},
                                                        {"0/99/0.png", "x"}}) {
    auto bad = Get(base + path);
    ASSERT_TRUE(bad) << path;
    EXPECT_EQ(bad->status, 400) << path;
    EXPECT_EQ(ErrorCode(bad), "invalid_argument") << path;
    EXPECT_EQ(Body(bad)["error"]["details"]["parameter"], param) << path;
  }
  auto missing = Get("/api/v1/runs/999/tiles/4/0/0.png");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  const int64_t no_grid = StoreRun(gt, std::nullopt);
  auto none =
      Get("/api/v1/runs/" + std::to_string(no_grid) + "/tiles/4/0/0.png");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 404);
  EXPECT_THAT(Body(none)["error"]["message"].get<std::string>(),
              HasSubstr("no occupancy grid"));
  auto anonymous = server_->Client("")->Get(base + "4/0/-1.png");
  ASSERT_TRUE(anonymous);
  EXPECT_EQ(anonymous->status, 401);
}

TEST_F(ViewerApiTest, MapFrameResultsArePlacedByTheGroundTruthAlignment) {
  // The run's map frame is the building turned by 30 deg and shifted: its
  // map_T_base = map_T_building * building_T_base.
  const Rigid2d map_T_building(0.7, -1.3, std::numbers::pi / 6);
  std::vector<storage::RunPose> map_poses;
  for (const auto& p : GroundTruth()) {
    map_poses.push_back(
        {p.t,
         Rigid3d::FromRigid2(map_T_building * p.frame_T_base.ToRigid2()),
         "test"});
  }
  const int64_t run = StoreRun(map_poses, Grid("map"));
  auto geo = Get("/api/v1/runs/" + std::to_string(run) +
                 "/trajectory.geojson?tolerance_mm=0");
  ASSERT_TRUE(geo);
  ASSERT_EQ(geo->status, 200) << geo->body;
  const auto j = Body(geo);
  EXPECT_EQ(j["type"], "FeatureCollection");
  const auto& f = j["features"][0];
  EXPECT_EQ(f["geometry"]["type"], "LineString");
  EXPECT_EQ(f["properties"]["placement"], "aligned");
  const Rigid2d building_T_map = map_T_building.inverse();
  EXPECT_NEAR(f["properties"]["building_T_map"]["x_m"].get<double>(),
              building_T_map.x(),
              1e-6);
  EXPECT_NEAR(f["properties"]["building_T_map"]["theta_rad"].get<double>(),
              building_T_map.theta(),
              1e-6);
  // Drawn in the building frame: the ground truth again.
  const auto gt = GroundTruth();
  const auto& coords = f["geometry"]["coordinates"];
  ASSERT_EQ(coords.size(), gt.size());
  for (size_t i = 0; i < gt.size(); i += 7) {
    EXPECT_NEAR(
        coords[i][0].get<double>(), gt[i].frame_T_base.translation().x(), 1e-5);
    EXPECT_NEAR(
        coords[i][1].get<double>(), gt[i].frame_T_base.translation().y(), 1e-5);
  }
  // Simplified by default, within 1 cm of the full line.
  auto simple =
      Body(Get("/api/v1/runs/" + std::to_string(run) + "/trajectory.geojson"));
  EXPECT_LT(simple["features"][0]["geometry"]["coordinates"].size(),
            coords.size());

  // The map-frame grid lands where building_T_map puts it: the centre of
  // occupied cell (3, 5) in the map frame.
  const Eigen::Vector2d cell_map(1 + 3.5 / 16, 2 + 5.5 / 16);
  const Eigen::Vector2d cell_b = building_T_map * cell_map;
  const int z = 6;  // 1/64 m a pixel: the rotated cell covers its centre pixel.
  const double span = 256.0 / 64;
  const int64_t tx = static_cast<int64_t>(std::floor(cell_b.x() / span));
  const int64_t ty = static_cast<int64_t>(std::floor(-cell_b.y() / span));
  const tiles::RgbaImage img = Tile(Get(
      "/api/v1/runs/" + std::to_string(run) + "/tiles/" + std::to_string(z) +
      "/" + std::to_string(tx) + "/" + std::to_string(ty) + ".png"));
  ASSERT_EQ(img.width, 256);
  const int px = static_cast<int>(std::floor((cell_b.x() - tx * span) * 64));
  const int py = static_cast<int>(std::floor((-cell_b.y() - ty * span) * 64));
  EXPECT_EQ(Pixel(img, px, py), (std::array<uint8_t, 4>{20, 20, 20, 255}));
}

TEST_F(ViewerApiTest, RegisteredRunsAreDrawnFromTheirBuildingTrajectory) {
  const auto gt = GroundTruth();
  std::vector<storage::RunPose> map_poses;
  const Rigid2d map_T_building(2, 3, 1.0);
  for (const auto& p : gt) {
    map_poses.push_back(
        {p.t,
         Rigid3d::FromRigid2(map_T_building * p.frame_T_base.ToRigid2()),
         ""});
  }
  const int64_t run = StoreRun(map_poses, std::nullopt, gt);
  const auto j = Body(Get("/api/v1/runs/" + std::to_string(run) +
                          "/trajectory.geojson?tolerance_mm=0"));
  const auto& f = j["features"][0];
  EXPECT_EQ(f["properties"]["placement"], "registered");
  EXPECT_NEAR(
      f["properties"]["building_T_map"]["theta_rad"].get<double>(), -1.0, 1e-6);
  EXPECT_NEAR(f["geometry"]["coordinates"].back()[0].get<double>(),
              gt.back().frame_T_base.translation().x(),
              1e-6);
  auto bad = Get("/api/v1/runs/" + std::to_string(run) +
                 "/trajectory.geojson?tolerance_mm=-1");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
}

TEST_F(ViewerApiTest, LandmarksFramesAndWifi) {
  auto dir = storage::DataDir::Open(server_->data_dir(), false);
  ASSERT_TRUE(dir.ok());
  storage::SurveyStore store(dir->db());
  auto landmarks = store.Landmarks(SurveyId(survey_));
  ASSERT_TRUE(landmarks.ok());
  ASSERT_FALSE(landmarks->empty());
  const auto geo =
      Body(Get("/api/v1/surveys/" + survey_ + "/landmarks.geojson"));
  ASSERT_EQ(geo["features"].size(), landmarks->size());
  for (size_t i = 0; i < landmarks->size(); ++i) {
    const auto& f = geo["features"][i];
    EXPECT_EQ(f["properties"]["text"], (*landmarks)[i].text);
    EXPECT_NEAR(f["geometry"]["coordinates"][0].get<double>(),
                (*landmarks)[i].x_m,
                1e-6);
    EXPECT_NEAR(f["geometry"]["coordinates"][1].get<double>(),
                (*landmarks)[i].y_m,
                1e-6);
  }
  EXPECT_EQ(Get("/api/v1/surveys/nope/landmarks.geojson")->status, 404);

  const auto frames =
      Body(Get("/api/v1/surveys/" + survey_ + "/frames?step=4&limit=2"));
  ASSERT_EQ(frames["frames"].size(), 2u) << frames.dump();
  EXPECT_EQ(frames["frames"][1]["index"], 4);
  EXPECT_EQ(frames["total"], 13);
  std::vector<StoredFrame> stored;
  ASSERT_TRUE(store
                  .ForEach<streams::Frames>(
                      SurveyId(survey_),
                      {},
                      [&](std::span<const StoredFrame> b) {
                        stored.insert(stored.end(), b.begin(), b.end());
                        return Status::Ok();
                      })
                  .ok());
  auto rgb = Get(frames["frames"][1]["rgb_url"].get<std::string>());
  ASSERT_TRUE(rgb);
  ASSERT_EQ(rgb->status, 200);
  EXPECT_EQ(rgb->get_header_value("Content-Type"), "image/jpeg");
  EXPECT_EQ(rgb->body, *dir->frames().Get(stored[4].rgb_sha256));
  const std::string etag = rgb->get_header_value("ETag");
  EXPECT_EQ(Get(frames["frames"][1]["rgb_url"].get<std::string>(),
                {{"If-None-Match", etag}})
                ->status,
            304);
  auto thumb = Get("/api/v1/surveys/" + survey_ + "/frames/4/rgb?width=64");
  ASSERT_TRUE(thumb);
  ASSERT_EQ(thumb->status, 200);
  auto decoded = slam::DecodeRgb(std::span<const uint8_t>(
      reinterpret_cast<const uint8_t*>(thumb->body.data()),
      thumb->body.size()));
  ASSERT_TRUE(decoded.ok());
  EXPECT_EQ(decoded->width_px, 64);
  EXPECT_EQ(decoded->height_px, 48);
  EXPECT_EQ(Get("/api/v1/surveys/" + survey_ + "/frames/13/rgb")->status, 404);
  EXPECT_EQ(Get("/api/v1/surveys/" + survey_ + "/frames/4/rgb?width=3")->status,
            400);

  std::vector<WifiScan> scans;
  ASSERT_TRUE(store
                  .ForEach<streams::Wifi>(
                      SurveyId(survey_),
                      {},
                      [&](std::span<const WifiScan> b) {
                        scans.insert(scans.end(), b.begin(), b.end());
                        return Status::Ok();
                      })
                  .ok());
  ASSERT_GE(scans.size(), 4u);
  const std::string window = "?from_ns=" + std::to_string(scans[1].t.ns()) +
                             "&to_ns=" + std::to_string(scans[2].t.ns());
  const auto wifi = Body(Get("/api/v1/surveys/" + survey_ + "/wifi" + window));
  ASSERT_EQ(wifi["scans"].size(), 2u) << wifi.dump();
  EXPECT_EQ(wifi["scans"][0]["t_ns"], scans[1].t.ns());
  EXPECT_EQ(wifi["scans"][0]["readings"].size(), scans[1].readings.size());
  EXPECT_EQ(wifi["scans"][0]["readings"][0]["bssid"],
            scans[1].readings[0].bssid.ToString());
  const auto limited =
      Body(Get("/api/v1/surveys/" + survey_ + "/wifi?limit=1"));
  EXPECT_EQ(limited["scans"].size(), 1u);
  EXPECT_EQ(limited["truncated"], true);
  EXPECT_EQ(
      Get("/api/v1/surveys/" + survey_ + "/wifi?from_ns=5&to_ns=1")->status,
      400);
}

// The built-in fingerprint service before any map is built: an empty list,
// 404 for a map, 409 for a query (nothing to locate with), 400s naming the
// field for malformed queries.
TEST_F(ViewerApiTest, FingerprintRoutesBeforeAnyMapIsBuilt) {
  auto list = Get("/api/v1/fingerprint-maps");
  ASSERT_TRUE(list);
  EXPECT_EQ(list->status, 200);
  EXPECT_EQ(Body(list)["total"], 0);
  for (const std::string path :
       {"/api/v1/fingerprint-maps/1",
        "/api/v1/fingerprint-maps/1/sites.geojson",
        "/api/v1/fingerprint-maps/1/aps/aa:bb:cc:dd:ee:ff/tiles/4/0/0.png"}) {
    auto r = Get(path);
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 404) << path;
    EXPECT_EQ(ErrorCode(r), "not_found") << path;
  }
  const std::string query =
      R"({"scans":[{"readings":[{"bssid":"aa:bb:cc:dd:ee:ff","rssi_dbm":-60}]}]})";
  auto locate = client_->Post("/api/v1/locate", query, "application/json");
  ASSERT_TRUE(locate);
  EXPECT_EQ(locate->status, 409);
  EXPECT_EQ(ErrorCode(locate), "conflict");
  auto bad =
      client_->Post("/api/v1/locate", R"({"scans":[]})", "application/json");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
  EXPECT_EQ(Body(bad)["error"]["details"]["field"], "scans");
  auto bad_bssid = client_->Post(
      "/api/v1/locate",
      R"({"scans":[{"readings":[{"bssid":"zz","rssi_dbm":-60}]}]})",
      "application/json");
  ASSERT_TRUE(bad_bssid);
  EXPECT_EQ(Body(bad_bssid)["error"]["details"]["field"],
            "scans[0].readings[0].bssid");
  // The locate scope may locate (and gets the same answer).
  auto as_locate = server_->Client(server_->tokens().locate)
                       ->Post("/api/v1/locate", query, "application/json");
  ASSERT_TRUE(as_locate);
  EXPECT_EQ(as_locate->status, 409);
}

// What the fingerprint module will provide, in memory.
class FakeFingerprints : public server::tiles::FingerprintTileSource,
                         public server::fingerprints::Locator {
 public:
  StatusOr<std::vector<server::tiles::FingerprintMapInfo>> ListMaps() override {
    return std::vector{Info()};
  }
  StatusOr<std::optional<server::tiles::FingerprintMapInfo>> FindMap(
      std::string_view id) override {
    if (id != "7") return std::optional<server::tiles::FingerprintMapInfo>();
    return std::optional(Info());
  }
  StatusOr<std::optional<std::vector<server::tiles::FingerprintSite>>> Sites(
      std::string_view id) override {
    if (id != "7") {
      return std::optional<std::vector<server::tiles::FingerprintSite>>();
    }
    return std::optional(std::vector<server::tiles::FingerprintSite>{
        {1.0, 1.0, 20, {{"aa:bb:cc:dd:ee:01", -45, 2, 20}}},
        {3.0,
         1.0,
         20,
         {{"aa:bb:cc:dd:ee:01", -75, 3, 20}, {"aa:bb:cc:dd:ee:02", -60, 1, 5}}},
    });
  }
  StatusOr<server::fingerprints::LocateResult> Locate(
      const server::fingerprints::LocateQuery& q) override {
    last_scans = q.scans.size();
    return server::fingerprints::LocateResult{"7", 2.0, 1.5, 1.2, "kl"};
  }
  static server::tiles::FingerprintMapInfo Info() {
    server::tiles::FingerprintMapInfo m;
    m.id = "7";
    m.name = "floor 2";
    m.survey_id = "s";
    m.site_count = 2;
    m.version = "v1";
    m.aps = {{"aa:bb:cc:dd:ee:01", "lab", 2, -75, -45},
             {"aa:bb:cc:dd:ee:02", "lab", 1, -60, -60}};
    return m;
  }
  size_t last_scans = 0;
};

TEST(ViewerFingerprintTest, HeatmapTilesSitesAndLocateThroughTheSource) {
  auto fake = std::make_shared<FakeFingerprints>();
  TestServer s([&](server::ServerOptions& o) {
    o.fingerprint_maps = fake;
    o.locator = fake;
  });
  auto c = s.Client(s.tokens().analyst);
  const auto list = Body(c->Get("/api/v1/fingerprint-maps"));
  ASSERT_EQ(list["fingerprint_maps"].size(), 1u) << list.dump();
  const auto map = Body(c->Get("/api/v1/fingerprint-maps/7"));
  ASSERT_EQ(map["aps"].size(), 2u);
  EXPECT_EQ(map["legend"]["unit"], "dBm");
  EXPECT_EQ(map["legend"]["stops"].size(), server::tiles::HeatmapRamp().size());
  EXPECT_EQ(c->Get("/api/v1/fingerprint-maps/8")->status, 404);

  // Zoom 4, tile (0, -1): the site at (1, 1) is under pixel (16, 239).
  auto res = c->Get(
      "/api/v1/fingerprint-maps/7/aps/AA:BB:CC:DD:EE:01/tiles/4/0/-1.png");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  auto img = server::tiles::DecodePng(res->body);
  ASSERT_TRUE(img.ok());
  const server::tiles::HeatmapOptions o;
  const server::tiles::HeatmapTileRenderer r({{1, 1, -45}, {3, 1, -75}}, o);
  const auto v = *r.ValueAt(16.5 / 16, 16 - 239.5 / 16);
  const auto rgb = server::tiles::HeatmapColour(v, o);
  EXPECT_EQ(Pixel(*img, 16, 239),
            (std::array<uint8_t, 4>{rgb[0], rgb[1], rgb[2], o.alpha}));
  EXPECT_NEAR(v, -45, 0.5);
  EXPECT_EQ(Pixel(*img, 200, 10)[3], 0);  // No data there.
  EXPECT_EQ(
      c->Get(
           "/api/v1/fingerprint-maps/7/aps/aa:bb:cc:dd:ee:09/tiles/4/0/-1.png")
          ->status,
      404);
  auto etag = res->get_header_value("ETag");
  EXPECT_EQ(
      c->Get(
           "/api/v1/fingerprint-maps/7/aps/aa:bb:cc:dd:ee:01/tiles/4/0/-1.png",
           {{"If-None-Match", etag}})
          ->status,
      304);

  const auto sites = Body(c->Get(
      "/api/v1/fingerprint-maps/7/sites.geojson?bssid=aa:bb:cc:dd:ee:02"));
  ASSERT_EQ(sites["features"].size(), 1u);
  EXPECT_EQ(sites["features"][0]["properties"]["mean_rssi_dbm"], -60);
  EXPECT_EQ(sites["features"][0]["geometry"]["coordinates"][0], 3.0);

  auto located = c->Post(
      "/api/v1/locate",
      R"({"map_id":"7","scans":[{"t_ns":5,"readings":[{"bssid":"aa:bb:cc:dd:ee:01","rssi_dbm":-50}]},{"readings":[]}]})",
      "application/json");
  ASSERT_TRUE(located);
  ASSERT_EQ(located->status, 200) << located->body;
  const auto j = Body(located);
  EXPECT_EQ(j["position"]["x_m"], 2.0);
  EXPECT_EQ(j["uncertainty_m"], 1.2);
  EXPECT_EQ(fake->last_scans, 2u);
}

TEST(ViewerFilesTest, TheViewerIsServedWithoutAToken) {
  TestServer s;
  auto c = s.Client("");
  auto index = c->Get("/");
  ASSERT_TRUE(index);
  ASSERT_EQ(index->status, 200) << index->body;
  EXPECT_THAT(index->get_header_value("Content-Type"), HasSubstr("text/html"));
  EXPECT_THAT(index->body, HasSubstr("rfsurvey"));
  EXPECT_FALSE(index->get_header_value("Content-Security-Policy").empty());
  const std::string etag = index->get_header_value("ETag");
  EXPECT_EQ(c->Get("/", {{"If-None-Match", etag}})->status, 304);
  auto js = c->Get("/web/app.js");
  ASSERT_TRUE(js);
  EXPECT_EQ(js->status, 200);
  EXPECT_THAT(js->get_header_value("Content-Type"), HasSubstr("javascript"));
  for (const std::string bad : {"/web/../CMakeLists.txt",
                                "/web/%2e%2e/x",
                                "/web/.hidden",
                                "/web/nope.js",
                                "/web/a//b"}) {
    auto r = c->Get(bad);
    ASSERT_TRUE(r) << bad;
    EXPECT_EQ(r->status, 404) << bad;
    // The answer names the request, never the server's folders.
    EXPECT_THAT(r->body, Not(HasSubstr(rfs::testing::SourceDir().string())))
        << bad;
    EXPECT_THAT(r->body, Not(HasSubstr("/web/app"))) << bad;
  }
  // The build fetched Leaflet into the build tree's viewer
  // (web/CMakeLists.txt).
  auto leaflet = c->Get("/web/vendor/leaflet/leaflet.js");
  ASSERT_TRUE(leaflet);
  EXPECT_EQ(leaflet->status, 200);
  EXPECT_THAT(leaflet->get_header_value("Content-Type"),
              HasSubstr("javascript"));
  EXPECT_EQ(c->Get("/web/vendor/leaflet/leaflet.css")->status, 200);
  EXPECT_EQ(c->Get("/web/vendor/leaflet/images/marker-icon.png")->status, 200);
  auto missing = c->Get("/web/vendor/leaflet/nope.js");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_THAT(missing->body, HasSubstr("no file /web/vendor/leaflet/nope.js"));
  // A viewer without its vendor folder says what is missing.
  const auto bare = s.tmp() / "bare-web";
  std::filesystem::create_directories(bare / "app");
  std::ofstream(bare / "app" / "index.html") << "<!doctype html>";
  auto bare_server =
      TestServer([&](server::ServerOptions& o) { o.web_dir = bare; });
  auto leafless = bare_server.Client("")->Get("/web/vendor/leaflet/leaflet.js");
  ASSERT_TRUE(leafless);
  EXPECT_EQ(leafless->status, 404);
  EXPECT_THAT(leafless->body, HasSubstr("not installed on this server"));
  // The API still needs its token.
  EXPECT_EQ(c->Get("/api/v1/surveys")->status, 401);
  auto no_viewer =
      TestServer([](server::ServerOptions& o) { o.web_dir.clear(); });
  auto r = no_viewer.Client("")->Get("/");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
  EXPECT_THAT(r->body, HasSubstr("this server has no web viewer"));
}

}  // namespace
}  // namespace rfs
