#include "server/fingerprints/map_codec.h"

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace rfs::server::fingerprints {
namespace {

using nlohmann::json;

constexpr std::string_view kFormat = "rfsurvey-fingerprint-map";
constexpr int kVersion = 1;

json ToJson(const fingerprint::FingerprintMap& map) {
  json aps = json::array();
  for (const auto& ap : map.access_points) {
    aps.push_back({{"bssid", ap.bssid.ToString()},
                   {"ssid", ap.ssid},
                   {"freq_mhz", ap.freq_mhz}});
  }
  json sites = json::array();
  for (const auto& s : map.sites) {
    json fps = json::array();
    for (const auto& f : s.aps) {
      fps.push_back({{"ap", f.ap},
                     {"heard", f.heard},
                     {"snr_counts", f.snr_counts},
                     {"mean_rssi_dbm", f.mean_rssi_dbm},
                     {"std_rssi_db", f.std_rssi_db},
                     {"mean_snr_db", f.mean_snr_db},
                     {"std_snr_db", f.std_snr_db}});
    }
    json site = {{"x_m", s.position_m.x()},
                 {"y_m", s.position_m.y()},
                 {"t_ns", s.t.ns()},
                 {"scans", s.scans},
                 {"source", s.source},
                 {"aps", std::move(fps)}};
    if (s.building) site["building"] = *s.building;
    if (s.floor) site["floor"] = *s.floor;
    sites.push_back(std::move(site));
  }
  json out = {
      {"format", kFormat},
      {"version", kVersion},
      {"histogram",
       {{"bin_width_db", map.histogram.bin_width_db},
        {"max_snr_db", map.histogram.max_snr_db},
        {"default_noise_floor_dbm", map.histogram.default_noise_floor_dbm}}},
      {"access_points", std::move(aps)},
      {"sites", std::move(sites)}};
  // Optional: maps of unnamed buildings (and earlier builds) have none.
  if (!map.buildings.empty()) out["buildings"] = map.buildings;
  if (!map.scans.empty()) {
    json scans = json::array();
    for (const auto& f : map.scans) {
      std::vector<uint32_t> ap;
      std::vector<float> rssi;
      for (const auto& r : f.readings) {
        ap.push_back(r.ap);
        rssi.push_back(r.rssi_dbm);
      }
      json scan = {{"x_m", f.position_m.x()},
                   {"y_m", f.position_m.y()},
                   {"t_ns", f.t.ns()},
                   {"site", f.site},
                   {"ap", std::move(ap)},
                   {"rssi_dbm", std::move(rssi)}};
      if (f.building) scan["building"] = *f.building;
      if (f.floor) scan["floor"] = *f.floor;
      scans.push_back(std::move(scan));
    }
    out["scans"] = std::move(scans);
  }
  return out;
}

// Reads j[key] as T, or fails naming `where.key`.
template <typename T>
Status Read(const json& j,
            std::string_view key,
            const std::string& where,
            T& out) {
  const auto it = j.find(key);
  const std::string field =
      where.empty() ? std::string(key) : where + "." + std::string(key);
  if (it == j.end()) return InvalidArgumentError("is missing", field);
  try {
    out = it->get<T>();
  } catch (const json::exception&) {
    return InvalidArgumentError("has the wrong type", field);
  }
  return Status::Ok();
}

// The format, version and histogram options of a map document.
StatusOr<fingerprint::HistogramOptions> ReadHeader(const json& j) {
  std::string format;
  RFS_RETURN_IF_ERROR(Read(j, "format", "", format));
  if (format != kFormat) {
    return InvalidArgumentError(
        "is '" + format + "', not '" + std::string(kFormat) + "'", "format");
  }
  int version = 0;
  RFS_RETURN_IF_ERROR(Read(j, "version", "", version));
  if (version != kVersion) {
    return InvalidArgumentError("version " + std::to_string(version) +
                                    " is not supported (this build reads " +
                                    std::to_string(kVersion) + ")",
                                "version");
  }
  if (!j.contains("histogram") || !j["histogram"].is_object()) {
    return InvalidArgumentError("is missing", "histogram");
  }
  const json& h = j["histogram"];
  fingerprint::HistogramOptions histogram;
  RFS_RETURN_IF_ERROR(
      Read(h, "bin_width_db", "histogram", histogram.bin_width_db));
  RFS_RETURN_IF_ERROR(Read(h, "max_snr_db", "histogram", histogram.max_snr_db));
  RFS_RETURN_IF_ERROR(Read(h,
                           "default_noise_floor_dbm",
                           "histogram",
                           histogram.default_noise_floor_dbm));
  return histogram;
}

StatusOr<fingerprint::AccessPointInfo> ReadAccessPoint(
    const json& a, const std::string& where) {
  if (!a.is_object()) return InvalidArgumentError("not an object", where);
  std::string bssid;
  fingerprint::AccessPointInfo ap;
  RFS_RETURN_IF_ERROR(Read(a, "bssid", where, bssid));
  auto parsed = Bssid::Parse(bssid);
  if (!parsed.ok())
    return InvalidArgumentError("not a BSSID", where + ".bssid");
  ap.bssid = *parsed;
  RFS_RETURN_IF_ERROR(Read(a, "ssid", where, ap.ssid));
  RFS_RETURN_IF_ERROR(Read(a, "freq_mhz", where, ap.freq_mhz));
  return ap;
}

StatusOr<fingerprint::ApFingerprint> ReadApFingerprint(const json& f,
                                                       const std::string& at) {
  if (!f.is_object()) return InvalidArgumentError("not an object", at);
  fingerprint::ApFingerprint fp;
  RFS_RETURN_IF_ERROR(Read(f, "ap", at, fp.ap));
  RFS_RETURN_IF_ERROR(Read(f, "heard", at, fp.heard));
  RFS_RETURN_IF_ERROR(Read(f, "snr_counts", at, fp.snr_counts));
  RFS_RETURN_IF_ERROR(Read(f, "mean_rssi_dbm", at, fp.mean_rssi_dbm));
  RFS_RETURN_IF_ERROR(Read(f, "std_rssi_db", at, fp.std_rssi_db));
  RFS_RETURN_IF_ERROR(Read(f, "mean_snr_db", at, fp.mean_snr_db));
  RFS_RETURN_IF_ERROR(Read(f, "std_snr_db", at, fp.std_snr_db));
  return fp;
}

StatusOr<fingerprint::Site> ReadSite(const json& s, const std::string& where) {
  if (!s.is_object()) return InvalidArgumentError("not an object", where);
  fingerprint::Site site;
  double x = 0, y = 0;
  int64_t t_ns = 0;
  RFS_RETURN_IF_ERROR(Read(s, "x_m", where, x));
  RFS_RETURN_IF_ERROR(Read(s, "y_m", where, y));
  RFS_RETURN_IF_ERROR(Read(s, "t_ns", where, t_ns));
  RFS_RETURN_IF_ERROR(Read(s, "scans", where, site.scans));
  RFS_RETURN_IF_ERROR(Read(s, "source", where, site.source));
  site.position_m = {x, y};
  site.t = Time::FromNs(t_ns);
  if (s.contains("building")) {
    int building = 0;
    RFS_RETURN_IF_ERROR(Read(s, "building", where, building));
    site.building = building;
  }
  if (s.contains("floor")) {
    int floor = 0;
    RFS_RETURN_IF_ERROR(Read(s, "floor", where, floor));
    site.floor = floor;
  }
  if (!s.contains("aps") || !s["aps"].is_array()) {
    return InvalidArgumentError("must be an array", where + ".aps");
  }
  for (size_t k = 0; k < s["aps"].size(); ++k) {
    RFS_ASSIGN_OR_RETURN(
        fingerprint::ApFingerprint fp,
        ReadApFingerprint(s["aps"][k],
                          where + ".aps[" + std::to_string(k) + "]"));
    site.aps.push_back(std::move(fp));
  }
  return site;
}

StatusOr<fingerprint::ScanFingerprint> ReadScan(const json& s,
                                                const std::string& where) {
  if (!s.is_object()) return InvalidArgumentError("not an object", where);
  fingerprint::ScanFingerprint f;
  double x = 0, y = 0;
  int64_t t_ns = 0;
  std::vector<uint32_t> ap;
  std::vector<float> rssi;
  RFS_RETURN_IF_ERROR(Read(s, "x_m", where, x));
  RFS_RETURN_IF_ERROR(Read(s, "y_m", where, y));
  RFS_RETURN_IF_ERROR(Read(s, "t_ns", where, t_ns));
  RFS_RETURN_IF_ERROR(Read(s, "site", where, f.site));
  RFS_RETURN_IF_ERROR(Read(s, "ap", where, ap));
  RFS_RETURN_IF_ERROR(Read(s, "rssi_dbm", where, rssi));
  if (ap.size() != rssi.size()) {
    return InvalidArgumentError("must have as many entries as ap",
                                where + ".rssi_dbm");
  }
  for (const char* key : {"building", "floor"}) {
    if (!s.contains(key)) continue;
    int value = 0;
    RFS_RETURN_IF_ERROR(Read(s, key, where, value));
    (std::string_view(key) == "floor" ? f.floor : f.building) = value;
  }
  f.position_m = {x, y};
  f.t = Time::FromNs(t_ns);
  for (size_t r = 0; r < ap.size(); ++r) f.readings.push_back({ap[r], rssi[r]});
  return f;
}

StatusOr<fingerprint::FingerprintMap> FromJson(const json& j) {
  if (!j.is_object()) return InvalidArgumentError("not an object", "map");
  fingerprint::FingerprintMap map;
  RFS_ASSIGN_OR_RETURN(map.histogram, ReadHeader(j));
  if (!j.contains("access_points") || !j["access_points"].is_array()) {
    return InvalidArgumentError("must be an array", "access_points");
  }
  for (size_t i = 0; i < j["access_points"].size(); ++i) {
    RFS_ASSIGN_OR_RETURN(
        fingerprint::AccessPointInfo ap,
        ReadAccessPoint(j["access_points"][i],
                        "access_points[" + std::to_string(i) + "]"));
    map.access_points.push_back(std::move(ap));
  }
  if (j.contains("buildings")) {
    RFS_RETURN_IF_ERROR(Read(j, "buildings", "", map.buildings));
  }
  if (!j.contains("sites") || !j["sites"].is_array()) {
    return InvalidArgumentError("must be an array", "sites");
  }
  for (size_t i = 0; i < j["sites"].size(); ++i) {
    RFS_ASSIGN_OR_RETURN(
        fingerprint::Site site,
        ReadSite(j["sites"][i], "sites[" + std::to_string(i) + "]"));
    map.sites.push_back(std::move(site));
  }
  if (j.contains("scans")) {
    if (!j["scans"].is_array()) {
      return InvalidArgumentError("must be an array", "scans");
    }
    for (size_t i = 0; i < j["scans"].size(); ++i) {
      RFS_ASSIGN_OR_RETURN(
          fingerprint::ScanFingerprint f,
          ReadScan(j["scans"][i], "scans[" + std::to_string(i) + "]"));
      map.scans.push_back(std::move(f));
    }
  }
  RFS_RETURN_IF_ERROR(map.Validate());
  return map;
}

}  // namespace

std::string EncodeMapCbor(const fingerprint::FingerprintMap& map) {
  const std::vector<uint8_t> bytes = json::to_cbor(ToJson(map));
  return std::string(bytes.begin(), bytes.end());
}

std::string EncodeMapJson(const fingerprint::FingerprintMap& map) {
  return ToJson(map).dump();
}

StatusOr<fingerprint::FingerprintMap> DecodeMap(std::string_view bytes) {
  if (bytes.empty()) return InvalidArgumentError("is empty", "map");
  const bool is_json = bytes.front() == '{';
  json j = is_json ? json::parse(bytes, nullptr, false)
                   : json::from_cbor(bytes, true, false);
  if (j.is_discarded()) {
    return InvalidArgumentError(
        is_json ? "is not valid JSON" : "is not valid CBOR", "map");
  }
  return FromJson(j);
}

}  // namespace rfs::server::fingerprints
