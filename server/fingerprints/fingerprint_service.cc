#include "server/fingerprints/fingerprint_service.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "core/time.h"
#include "ingest/manifest.h"
#include "server/fingerprints/locator.h"
#include "server/fingerprints/map_codec.h"
#include "storage/survey_store.h"

namespace rfs::server::fingerprints {
namespace {

std::string MapIdOf(int64_t key) { return std::to_string(key); }

std::optional<slam::Georeferencer> GeoreferencerOf(storage::Database& db,
                                                   const SurveyId& survey) {
  auto record = storage::SurveyStore(db).Find(survey);
  if (!record.ok() || !record->has_value()) return std::nullopt;
  ingest::ValidationReport report;
  auto manifest = ingest::ParseManifest((*record)->manifest_json, report);
  if (!manifest.ok() || !manifest->georeference) return std::nullopt;
  const auto& g = *manifest->georeference;
  slam::GeoOrigin origin{
      g.latitude_deg, g.longitude_deg, g.height_m, g.heading_deg};
  auto geo = slam::Georeferencer::Create(origin);
  if (!geo.ok()) return std::nullopt;
  return std::move(*geo);
}

// The viewer's view of a map: per-AP site counts and mean ranges, per-site
// mean readings.
void Describe(const fingerprint::FingerprintMap& map, LoadedMap& out) {
  const auto& r = out.record;
  tiles::FingerprintMapInfo& info = out.info;
  info.id = MapIdOf(r.id);
  info.name = r.name;
  info.survey_id = r.survey_id.value();
  if (r.run) info.run_id = r.run->value();
  info.site_count = static_cast<int64_t>(map.sites.size());
  info.version = std::to_string(r.version);
  info.created_at = Rfc3339(r.created_at);
  info.frame = r.frame;
  info.summary_json = r.summary_json;
  if (!map.sites.empty() && map.sites.front().floor) {
    info.floor = std::to_string(*map.sites.front().floor);
  }
  for (const std::string& b : map.buildings)
    info.building += (info.building.empty() ? "" : ",") + b;
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<tiles::FingerprintApInfo> aps(map.access_points.size());
  for (size_t i = 0; i < aps.size(); ++i) {
    aps[i].bssid = map.access_points[i].bssid.ToString();
    aps[i].ssid = map.access_points[i].ssid;
    aps[i].min_rssi_dbm = inf;
    aps[i].max_rssi_dbm = -inf;
  }
  out.sites.reserve(map.sites.size());
  for (const auto& s : map.sites) {
    tiles::FingerprintSite site;
    site.x_m = s.position_m.x();
    site.y_m = s.position_m.y();
    site.scans = static_cast<int64_t>(std::lround(s.scans));
    for (const auto& f : s.aps) {
      auto& ap = aps[f.ap];
      ++ap.site_count;
      ap.min_rssi_dbm = std::min(ap.min_rssi_dbm, f.mean_rssi_dbm);
      ap.max_rssi_dbm = std::max(ap.max_rssi_dbm, f.mean_rssi_dbm);
      site.readings.push_back({ap.bssid,
                               f.mean_rssi_dbm,
                               f.std_rssi_db,
                               static_cast<int64_t>(std::lround(f.heard))});
    }
    out.sites.push_back(std::move(site));
  }
  for (auto& ap : aps) {
    if (ap.site_count == 0) ap.min_rssi_dbm = ap.max_rssi_dbm = 0;
  }
  info.aps = std::move(aps);
}

}  // namespace

fingerprints::LocateResult ToLocateResult(const LocateAnswer& a) {
  fingerprints::LocateResult r;
  r.map_id = a.map_id;
  r.x_m = a.location.position_m.x();
  r.y_m = a.location.position_m.y();
  r.uncertainty_m = a.location.uncertainty_m;
  r.method = std::string(fingerprint::MethodName(a.location.method));
  r.frame = a.frame;
  r.building = a.building;
  r.floor = a.location.floor;
  r.building_confidence = a.location.building_confidence;
  r.floor_confidence = a.location.floor_confidence;
  r.scans = a.location.scans;
  r.aps_heard = a.location.aps_heard;
  r.aps_unknown = a.location.aps_unknown;
  for (size_t i = 0; i < a.location.top_matches.size(); ++i) {
    const auto& m = a.location.top_matches[i];
    r.top_matches.push_back({m.position_m.x(),
                             m.position_m.y(),
                             a.match_buildings[i],
                             m.floor,
                             m.score,
                             m.weight});
  }
  if (a.calibration) {
    const auto& c = a.calibration->state;
    r.calibration =
        fingerprints::LocateResult::Calibration{a.calibration->device,
                                                c.correction.offset_db,
                                                c.correction.gain,
                                                c.calibrated,
                                                c.queries};
  }
  if (a.wgs84) {
    r.latitude_deg = a.wgs84->latitude_deg;
    r.longitude_deg = a.wgs84->longitude_deg;
  }
  return r;
}

FingerprintService::FingerprintService(DbPool& pool,
                                       fingerprint::LocalizerOptions options)
    : pool_(pool),
      options_(std::move(options)),
      maps_(std::make_shared<Snapshot>()) {}

std::shared_ptr<const FingerprintService::Snapshot>
FingerprintService::snapshot() const {
  std::shared_lock lock(mu_);
  return maps_;
}

Status FingerprintService::Refresh() {
  std::lock_guard refresh(refresh_mu_);
  RFS_ASSIGN_OR_RETURN(DbPool::Lease lease, pool_.Acquire());
  storage::FingerprintStore store(lease.db());
  RFS_ASSIGN_OR_RETURN(const auto token, store.ChangeToken());
  if (token == token_) return Status::Ok();
  RFS_ASSIGN_OR_RETURN(const auto records,
                       store.List(storage::JobState::kDone));
  const auto old = snapshot();
  auto next = std::make_shared<Snapshot>();
  for (const auto& record : records) {
    const std::string id = MapIdOf(record.id);
    if (auto it = old->find(id);
        it != old->end() && it->second->record.version == record.version) {
      (*next)[id] = it->second;
      continue;
    }
    RFS_ASSIGN_OR_RETURN(const auto cbor, store.LoadCbor(record.id));
    if (!cbor) continue;
    auto map = DecodeMap(*cbor);
    if (!map.ok()) {
      spdlog::error("fingerprint map {}: {}", id, map.status().ToString());
      continue;
    }
    auto localizer = fingerprint::Localizer::Create(*map, options_);
    if (!localizer.ok()) {
      spdlog::error(
          "fingerprint map {}: {}", id, localizer.status().ToString());
      continue;
    }
    auto loaded = std::make_shared<LoadedMap>(
        LoadedMap{record,
                  std::move(*localizer),
                  GeoreferencerOf(lease.db(), record.survey_id),
                  {},
                  {}});
    Describe(*map, *loaded);
    (*next)[id] = std::move(loaded);
  }
  {
    std::unique_lock lock(mu_);
    maps_ = std::move(next);
  }
  token_ = token;
  return Status::Ok();
}

std::shared_ptr<const LoadedMap> FingerprintService::Find(
    std::string_view id) const {
  const auto maps = snapshot();
  const auto it = maps->find(std::string(id));
  return it == maps->end() ? nullptr : it->second;
}

std::shared_ptr<const LoadedMap> FingerprintService::Newest() const {
  const auto maps = snapshot();
  std::shared_ptr<const LoadedMap> best;
  for (const auto& [id, m] : *maps) {
    if (!best || m->record.id > best->record.id) best = m;
  }
  return best;
}

namespace {

StatusOr<std::shared_ptr<const LoadedMap>> Pick(
    const FingerprintService& service, const std::optional<std::string>& id) {
  if (id) {
    auto m = service.Find(*id);
    if (!m) return NotFoundError("no fingerprint map '" + *id + "'", "map");
    return m;
  }
  auto m = service.Newest();
  if (!m) {
    return FailedPreconditionError(
        "no fingerprint map has been built yet (POST "
        "/api/v1/fingerprint-maps)");
  }
  return m;
}

LocateAnswer Answer(const LoadedMap& map, fingerprint::Location location) {
  LocateAnswer a;
  a.map_id = map.info.id;
  a.frame = map.record.frame;
  const auto& buildings = map.localizer.map().buildings;
  auto name = [&](const std::optional<int>& b) {
    return b ? std::optional<std::string>(buildings[static_cast<size_t>(*b)])
             : std::optional<std::string>();
  };
  a.building = name(location.building);
  for (const auto& m : location.top_matches)
    a.match_buildings.push_back(name(m.building));
  if (map.georeferencer && map.record.frame == "building") {
    a.wgs84 = map.georeferencer->ToWgs84(
        {location.position_m.x(), location.position_m.y(), 0.0});
  }
  a.location = std::move(location);
  return a;
}

}  // namespace

fingerprint::LocateOptions FingerprintService::LocateOptionsFor(
    const LocateRequest& request) {
  fingerprint::LocateOptions o;
  o.align_offset = request.align_offset;
  if (!request.device) return o;
  std::lock_guard lock(devices_mu_);
  const auto it = devices_.find(*request.device);
  if (it == devices_.end() || !it->second.calibrator.state().calibrated) {
    // Not calibrated yet: each window is aligned on its own.
    o.align_offset = true;
    return o;
  }
  o.correction = it->second.calibrator.state().correction;
  return o;
}

std::optional<DeviceCalibrationInfo> FingerprintService::Learn(
    const LocateRequest& request,
    const fingerprint::Localizer& localizer,
    const std::vector<WifiScan>& window) {
  if (!request.device) return std::nullopt;
  auto estimate = localizer.EstimateOffset(window);
  std::lock_guard lock(devices_mu_);
  auto it = devices_.find(*request.device);
  if (it == devices_.end()) {
    if (devices_.size() >= kMaxDevices) {
      auto oldest = devices_.begin();
      for (auto d = devices_.begin(); d != devices_.end(); ++d) {
        if (d->second.last_used < oldest->second.last_used) oldest = d;
      }
      devices_.erase(oldest);
    }
    it = devices_
             .emplace(*request.device,
                      Device{*fingerprint::DeviceCalibrator::Create(), 0})
             .first;
  }
  it->second.last_used = ++device_clock_;
  if (estimate.ok()) it->second.calibrator.Learn(std::move(*estimate), window);
  return DeviceCalibrationInfo{*request.device, it->second.calibrator.state()};
}

DeviceCalibrationInfo FingerprintService::Calibration(
    const std::string& device) const {
  std::lock_guard lock(devices_mu_);
  const auto it = devices_.find(device);
  if (it == devices_.end()) return {device, {}};
  return {device, it->second.calibrator.state()};
}

bool FingerprintService::ResetCalibration(const std::string& device) {
  std::lock_guard lock(devices_mu_);
  return devices_.erase(device) > 0;
}

StatusOr<LocateAnswer> FingerprintService::Locate(
    const LocateRequest& request) {
  RFS_ASSIGN_OR_RETURN(auto map, Pick(*this, request.map_id));
  if (request.windows.size() != 1) {
    return InvalidArgumentError("a locate request has one window", "scans");
  }
  const auto& window = request.windows.front();
  RFS_ASSIGN_OR_RETURN(
      auto location,
      map->localizer.Locate(window, request.method, LocateOptionsFor(request)));
  LocateAnswer answer = Answer(*map, std::move(location));
  answer.calibration = Learn(request, map->localizer, window);
  return answer;
}

StatusOr<std::vector<LocateAnswer>> FingerprintService::Track(
    const LocateRequest& request, const fingerprint::TrackerOptions& options) {
  RFS_ASSIGN_OR_RETURN(auto map, Pick(*this, request.map_id));
  fingerprint::TrackerOptions o = options;
  o.method = request.method;
  RFS_ASSIGN_OR_RETURN(auto tracker,
                       fingerprint::Tracker::Create(map->localizer, o));
  std::vector<LocateAnswer> out;
  for (size_t i = 0; i < request.windows.size(); ++i) {
    const auto& window = request.windows[i];
    auto location = tracker.Update(window, LocateOptionsFor(request));
    if (!location.ok()) {
      return Status(location.status().code(),
                    std::string(location.status().message()),
                    "windows[" + std::to_string(i) + "]");
    }
    out.push_back(Answer(*map, std::move(*location)));
    out.back().calibration = Learn(request, map->localizer, window);
  }
  return out;
}

StatusOr<std::vector<tiles::FingerprintMapInfo>>
FingerprintService::ListMaps() {
  const auto maps = snapshot();
  std::vector<const LoadedMap*> sorted;
  for (const auto& [id, m] : *maps) sorted.push_back(m.get());
  std::sort(sorted.begin(), sorted.end(), [](auto* a, auto* b) {
    return a->record.id < b->record.id;
  });
  std::vector<tiles::FingerprintMapInfo> out;
  for (const auto* m : sorted) out.push_back(m->info);
  return out;
}

StatusOr<std::optional<tiles::FingerprintMapInfo>> FingerprintService::FindMap(
    std::string_view id) {
  auto m = Find(id);
  if (!m) return std::optional<tiles::FingerprintMapInfo>();
  return std::optional<tiles::FingerprintMapInfo>(m->info);
}

StatusOr<std::optional<std::vector<tiles::FingerprintSite>>>
FingerprintService::Sites(std::string_view id) {
  auto m = Find(id);
  if (!m) return std::optional<std::vector<tiles::FingerprintSite>>();
  return std::optional<std::vector<tiles::FingerprintSite>>(m->sites);
}

StatusOr<fingerprints::LocateResult> FingerprintService::Locate(
    const fingerprints::LocateQuery& query) {
  LocateRequest request;
  request.map_id = query.map_id;
  RFS_ASSIGN_OR_RETURN(request.method, fingerprint::ParseMethod(query.method));
  request.device = query.device;
  request.align_offset = query.align_offset;
  RFS_ASSIGN_OR_RETURN(auto window, ScansFromReadings(query.scans));
  request.windows.push_back(std::move(window));
  RFS_ASSIGN_OR_RETURN(const LocateAnswer answer, Locate(request));
  return ToLocateResult(answer);
}

StatusOr<std::vector<WifiScan>> ScansFromReadings(
    const std::vector<fingerprints::LocateScan>& scans) {
  std::vector<WifiScan> out;
  out.reserve(scans.size());
  for (size_t i = 0; i < scans.size(); ++i) {
    WifiScan scan;
    // Scans without a time are taken 1 s apart (a typical scanner); only
    // the tracker looks at times.
    scan.t = scans[i].t_ns
                 ? Time::FromNs(*scans[i].t_ns)
                 : Time::FromNs(static_cast<int64_t>(i) * 1'000'000'000);
    for (size_t j = 0; j < scans[i].readings.size(); ++j) {
      const auto& r = scans[i].readings[j];
      auto bssid = Bssid::Parse(r.bssid);
      if (!bssid.ok()) {
        return InvalidArgumentError("not a BSSID",
                                    "scans[" + std::to_string(i) +
                                        "].readings[" + std::to_string(j) +
                                        "].bssid");
      }
      WifiReading reading;
      reading.bssid = *bssid;
      reading.rssi_dbm = r.rssi_dbm;
      reading.noise_dbm = r.noise_dbm;
      scan.readings.push_back(std::move(reading));
    }
    out.push_back(std::move(scan));
  }
  return out;
}

}  // namespace rfs::server::fingerprints
