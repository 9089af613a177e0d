#include "server/fingerprints/fingerprint_routes.h"

#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "server/fingerprints/fingerprint_api.h"

namespace rfs::server::fingerprints {
namespace {

using tiles::NotFound;

// Bumped whenever the heatmap renderer's output changes, so that cached
// tiles (and the browsers' copies, through the ETag) are not reused across
// the change.
constexpr const char* kHeatmapRendererVersion = "heat1";

nlohmann::json MapInfoJson(const tiles::FingerprintMapInfo& m,
                           const tiles::HeatmapOptions& o,
                           bool with_aps) {
  nlohmann::json j = {
      {"id", m.id},
      {"name", m.name},
      {"survey_id", m.survey_id},
      {"run_id", m.run_id ? nlohmann::json(*m.run_id) : nlohmann::json()},
      {"building", m.building},
      {"floor", m.floor},
      {"site_count", m.site_count},
      {"ap_count", m.aps.size()},
      {"version", m.version},
      {"created_at", m.created_at},
      {"frame", m.frame},
      {"url", "/api/v1/fingerprint-maps/" + m.id},
  };
  const nlohmann::json stats =
      nlohmann::json::parse(m.summary_json, nullptr, false);
  j["statistics"] = stats.is_discarded() ? nlohmann::json::object() : stats;
  if (with_aps) {
    nlohmann::json aps = nlohmann::json::array();
    for (const auto& ap : m.aps) {
      aps.push_back({{"bssid", ap.bssid},
                     {"ssid", ap.ssid},
                     {"site_count", ap.site_count},
                     {"min_rssi_dbm", ap.min_rssi_dbm},
                     {"max_rssi_dbm", ap.max_rssi_dbm},
                     {"tiles",
                      "/api/v1/fingerprint-maps/" + m.id + "/aps/" + ap.bssid +
                          "/tiles/{z}/{x}/{y}.png"}});
    }
    j["aps"] = std::move(aps);
    j["legend"] = tiles::LegendJson(o);
  }
  return j;
}

void NoFingerprints(http::Exchange& ex) {
  ex.Error(501,
           http::code::kNotImplemented,
           "fingerprint maps are not built by this server yet; the "
           "fingerprint issue adds them",
           {{"resource", "fingerprint-maps"}});
}

}  // namespace

FingerprintRoutes::FingerprintRoutes(
    std::shared_ptr<tiles::FingerprintTileSource> maps,
    std::shared_ptr<Locator> locator,
    tiles::HeatmapOptions heatmap,
    std::shared_ptr<tiles::TileResponder> tiles)
    : maps_(std::move(maps)),
      locator_(std::move(locator)),
      heatmap_(std::move(heatmap)),
      tiles_(std::move(tiles)) {}

void FingerprintRoutes::ListMaps(http::Exchange& ex) {
  if (!maps_) return NoFingerprints(ex);
  auto maps = maps_->ListMaps();
  if (!maps.ok()) return ex.StatusError(maps.status());
  nlohmann::json items = nlohmann::json::array();
  for (const auto& m : *maps) {
    items.push_back(MapInfoJson(m, heatmap_, false));
  }
  ex.Json(200, {{"fingerprint_maps", items}, {"total", maps->size()}});
}

std::optional<tiles::FingerprintMapInfo> FingerprintRoutes::FindMap(
    http::Exchange& ex) {
  const std::string id = ex.PathParam(1);
  auto map = maps_->FindMap(id);
  if (!map.ok()) {
    ex.StatusError(map.status());
    return std::nullopt;
  }
  if (!*map) {
    NotFound(ex, "no fingerprint map '" + id + "'");
    return std::nullopt;
  }
  return std::move(**map);
}

void FingerprintRoutes::GetMap(http::Exchange& ex) {
  if (!maps_) return NoFingerprints(ex);
  auto map = FindMap(ex);
  if (!map) return;
  ex.Json(200, MapInfoJson(*map, heatmap_, true));
}

void FingerprintRoutes::ApTile(http::Exchange& ex) {
  if (!maps_) return NoFingerprints(ex);
  auto map = FindMap(ex);
  if (!map) return;
  auto bssid = Bssid::Parse(ex.PathParam(2));
  if (!bssid.ok()) {
    return NotFound(ex, "'" + ex.PathParam(2) + "' is not a BSSID");
  }
  const std::string ap = bssid->ToString();
  const bool known = std::any_of(map->aps.begin(),
                                 map->aps.end(),
                                 [&](const auto& a) { return a.bssid == ap; });
  if (!known) {
    return NotFound(ex,
                    "fingerprint map '" + map->id + "' has no AP " + ap,
                    {{"bssid", ap}});
  }
  const auto key = tiles::ParseKey(ex, 3);
  if (!key) return;
  const std::string layer = map->id + "/" + map->version + "/" + ap;
  auto renderer = heatmaps_.Find(layer);
  if (!renderer) {
    auto sites = maps_->Sites(map->id);
    if (!sites.ok()) return ex.StatusError(sites.status());
    if (!*sites) return NotFound(ex, "no fingerprint map '" + map->id + "'");
    std::vector<tiles::ApSite> ap_sites;
    for (const auto& s : **sites) {
      for (const auto& r : s.readings) {
        if (r.bssid == ap) ap_sites.push_back({s.x_m, s.y_m, r.mean_rssi_dbm});
      }
    }
    renderer = std::make_shared<const tiles::HeatmapTileRenderer>(
        std::move(ap_sites), heatmap_);
    heatmaps_.Put(layer, renderer);
  }
  tiles_->Answer(ex,
                 std::string(kHeatmapRendererVersion) + "/" + layer,
                 *key,
                 renderer->Intersects(*key),
                 [&] { return renderer->Render(*key); });
}

void FingerprintRoutes::Sites(http::Exchange& ex) {
  if (!maps_) return NoFingerprints(ex);
  auto map = FindMap(ex);
  if (!map) return;
  std::optional<std::string> ap;
  if (auto b = ex.Query("bssid")) {
    auto parsed = Bssid::Parse(*b);
    if (!parsed.ok()) {
      return ex.Error(400,
                      http::code::kInvalidArgument,
                      "'bssid' is not a BSSID (aa:bb:cc:dd:ee:ff)",
                      {{"parameter", "bssid"}});
    }
    ap = parsed->ToString();
  }
  auto sites = maps_->Sites(map->id);
  if (!sites.ok()) return ex.StatusError(sites.status());
  if (!*sites) return NotFound(ex, "no fingerprint map '" + map->id + "'");
  nlohmann::json features = nlohmann::json::array();
  for (const auto& s : **sites) {
    nlohmann::json props = {{"kind", "fingerprint_site"},
                            {"scans", s.scans},
                            {"ap_count", s.readings.size()}};
    if (ap) {
      const auto it = std::find_if(
          s.readings.begin(), s.readings.end(), [&](const auto& r) {
            return r.bssid == *ap;
          });
      if (it == s.readings.end()) continue;
      props["bssid"] = *ap;
      props["mean_rssi_dbm"] = it->mean_rssi_dbm;
      props["std_db"] = it->std_db;
      props["samples"] = it->samples;
    }
    features.push_back(
        {{"type", "Feature"},
         {"geometry",
          {{"type", "Point"}, {"coordinates", tiles::Point(s.x_m, s.y_m)}}},
         {"properties", props}});
  }
  ex.Json(200,
          {{"type", "FeatureCollection"},
           {"frame", "building"},
           {"map_id", map->id},
           {"features", features}});
}

void FingerprintRoutes::Locate(http::Exchange& ex) {
  auto bad = [&](std::string message, std::string field) {
    ex.Error(400,
             http::code::kInvalidArgument,
             std::move(message),
             {{"field", field}});
  };
  auto q = ParseLocateQueryText(ex.body);
  if (!q.ok()) {
    return bad(std::string(q.status().message()),
               std::string(q.status().context()));
  }
  if (!locator_) {
    return ex.Error(501,
                    http::code::kNotImplemented,
                    "this server has no fingerprint localiser",
                    {{"resource", "locate"}});
  }
  auto result = locator_->Locate(*q);
  if (!result.ok()) {
    const Status& s = result.status();
    // A map the client named that does not exist is a bad request field,
    // like any other in the body.
    if (s.code() == StatusCode::kNotFound ||
        s.code() == StatusCode::kInvalidArgument) {
      return bad(
          std::string(s.message()),
          s.context().empty() ? std::string("map") : std::string(s.context()));
    }
    return ex.StatusError(s);
  }
  ex.Json(200, LocateResultJson(*result));
}

void FingerprintRoutes::AddRoutes(http::HttpServer& server) {
  const auth::ScopeSet analyst{auth::TokenScope::kAnalyst};
  const auth::ScopeSet locate{auth::TokenScope::kLocate,
                              auth::TokenScope::kAnalyst};
  auto add = [&](const char* method,
                 const char* path,
                 const auth::ScopeSet& scopes,
                 void (FingerprintRoutes::*f)(http::Exchange&)) {
    server.Add({method,
                path,
                scopes,
                [this, f](http::Exchange& ex) { (this->*f)(ex); },
                nullptr});
  };
  add("GET", "/api/v1/fingerprint-maps", analyst, &FingerprintRoutes::ListMaps);
  add("GET",
      "/api/v1/fingerprint-maps/{id}",
      analyst,
      &FingerprintRoutes::GetMap);
  add("GET",
      "/api/v1/fingerprint-maps/{id}/sites.geojson",
      analyst,
      &FingerprintRoutes::Sites);
  add("GET",
      "/api/v1/fingerprint-maps/{id}/aps/{bssid}/tiles/{z}/{x}/{y}.png",
      analyst,
      &FingerprintRoutes::ApTile);
  add("POST", "/api/v1/locate", locate, &FingerprintRoutes::Locate);
}

}  // namespace rfs::server::fingerprints
