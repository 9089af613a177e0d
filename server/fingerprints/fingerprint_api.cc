#include "server/fingerprints/fingerprint_api.h"

#include <simdjson.h>

#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "core/time.h"
#include "fingerprint/map_change.h"
#include "server/fingerprints/fingerprint_job.h"
#include "server/fingerprints/locator.h"
#include "server/fingerprints/map_codec.h"
#include "server/http/errors.h"
#include "storage/fingerprint_store.h"

namespace rfs::server::fingerprints {
namespace {

using nlohmann::json;

constexpr size_t kMaxReadings = 20'000;
constexpr size_t kMaxWindows = 2'000;

Status Bad(std::string message, std::string field) {
  return InvalidArgumentError(std::move(message), std::move(field));
}

// A device name: 1 to 128 printable ASCII characters (it names a URL path
// segment too, so no '/').
bool ValidDevice(std::string_view d) {
  if (d.empty() || d.size() > 128) return false;
  for (char c : d) {
    if (c < 0x21 || c > 0x7e || c == '/') return false;
  }
  return true;
}

// `where` names the reading in errors; it is called only on an error, so
// that a valid query of thousands of readings builds no field paths.
template <typename Where>
StatusOr<fingerprints::LocateReading> ParseReading(const json& r,
                                                   const Where& where) {
  if (!r.is_object()) return Bad("must be an object", where());
  const json* bssid_value = nullptr;
  const json* rssi_value = nullptr;
  const json* noise_value = nullptr;
  for (auto it = r.begin(); it != r.end(); ++it) {
    const std::string& k = it.key();
    if (k == "bssid") {
      bssid_value = &it.value();
    } else if (k == "rssi_dbm") {
      rssi_value = &it.value();
    } else if (k == "noise_dbm") {
      noise_value = &it.value();
    } else if (k != "t" && k != "ssid" && k != "freq_mhz") {
      return Bad("unknown field '" + k +
                     "'; a reading has bssid, rssi_dbm, t, noise_dbm",
                 where() + "." + k);
    }
  }
  if (bssid_value == nullptr || !bssid_value->is_string()) {
    return Bad("must be a string like \"aa:bb:cc:dd:ee:ff\"",
               where() + ".bssid");
  }
  const std::string& bssid_text = bssid_value->get_ref<const std::string&>();
  auto bssid = Bssid::Parse(bssid_text);
  if (!bssid.ok()) {
    return Bad("'" + bssid_text + "' is not a BSSID", where() + ".bssid");
  }
  if (rssi_value == nullptr || !rssi_value->is_number()) {
    return Bad("must be a number (dBm)", where() + ".rssi_dbm");
  }
  fingerprints::LocateReading reading;
  reading.bssid = bssid->ToString();
  reading.rssi_dbm = rssi_value->get<double>();
  if (!std::isfinite(reading.rssi_dbm) || reading.rssi_dbm < -150 ||
      reading.rssi_dbm > 0) {
    return Bad("must be between -150 and 0 dBm", where() + ".rssi_dbm");
  }
  if (noise_value != nullptr) {
    if (!noise_value->is_number()) {
      return Bad("must be a number (dBm)", where() + ".noise_dbm");
    }
    const double n = noise_value->get<double>();
    if (!std::isfinite(n) || n < -150 || n > 0) {
      return Bad("must be between -150 and 0 dBm", where() + ".noise_dbm");
    }
    reading.noise_dbm = n;
  }
  return reading;
}

// The query's options besides its readings: device, align_offset, map (or
// map_id) and method.
Status ParseQueryOptions(const json& body,
                         const std::string& prefix,
                         fingerprints::LocateQuery& q) {
  if (body.contains("device")) {
    const json& d = body["device"];
    if (!d.is_string() || !ValidDevice(d.get<std::string>())) {
      return Bad("must be a device name of 1 to 128 printable characters",
                 prefix + "device");
    }
    q.device = d.get<std::string>();
  }
  if (body.contains("align_offset")) {
    if (!body["align_offset"].is_boolean()) {
      return Bad("must be true or false", prefix + "align_offset");
    }
    q.align_offset = body["align_offset"].get<bool>();
  }
  for (const char* key : {"map", "map_id"}) {
    if (!body.contains(key)) continue;
    const json& m = body[key];
    if (m.is_string() && !m.get<std::string>().empty()) {
      q.map_id = m.get<std::string>();
    } else if (m.is_number_integer()) {
      q.map_id = std::to_string(m.get<int64_t>());
    } else {
      return Bad("must be a map id", prefix + key);
    }
  }
  if (body.contains("method")) {
    if (!body["method"].is_string()) {
      return Bad("must be one of kl, knn, wknn, horus", prefix + "method");
    }
    q.method = body["method"].get<std::string>();
    auto m = fingerprint::ParseMethod(q.method);
    if (!m.ok()) return Bad(m.status().message(), prefix + "method");
  }
  return Status::Ok();
}

// The "readings" form: readings with a time t (seconds) each, one scan per
// distinct time (a scanner reports every AP it heard in one sweep with one
// time stamp), in time order.
StatusOr<std::vector<fingerprints::LocateScan>> ParseReadingsByTime(
    const json& rs, const std::string& prefix) {
  if (!rs.is_array() || rs.empty()) {
    return Bad("must be a non-empty array of readings", prefix + "readings");
  }
  if (rs.size() > kMaxReadings) {
    return Bad("at most " + std::to_string(kMaxReadings) + " readings",
               prefix + "readings");
  }
  std::map<int64_t, fingerprints::LocateScan> by_time;
  for (size_t i = 0; i < rs.size(); ++i) {
    const auto at = [&] {
      return prefix + "readings[" + std::to_string(i) + "]";
    };
    RFS_ASSIGN_OR_RETURN(auto reading, ParseReading(rs[i], at));
    int64_t t_ns = 0;
    if (const auto t = rs[i].find("t"); t != rs[i].end()) {
      if (!t->is_number() || !std::isfinite(t->get<double>()) ||
          std::abs(t->get<double>()) > 1e10) {
        return Bad("must be a time in seconds", at() + ".t");
      }
      t_ns = std::llround(t->get<double>() * 1e9);
    }
    auto& scan = by_time[t_ns];
    scan.t_ns = t_ns;
    scan.readings.push_back(std::move(reading));
  }
  std::vector<fingerprints::LocateScan> scans;
  for (auto& [t, scan] : by_time) scans.push_back(std::move(scan));
  return scans;
}

// The viewer's "scans" form: [{"t_ns", "readings": [...]}].
StatusOr<std::vector<fingerprints::LocateScan>> ParseScans(
    const json& ss, const std::string& prefix) {
  if (!ss.is_array() || ss.empty() || ss.size() > 600) {
    return Bad("must be an array of 1 to 600 scans", prefix + "scans");
  }
  std::vector<fingerprints::LocateScan> scans;
  size_t total = 0;
  for (size_t i = 0; i < ss.size(); ++i) {
    const auto& s = ss[i];
    const std::string at = prefix + "scans[" + std::to_string(i) + "]";
    if (!s.is_object() || !s.contains("readings") ||
        !s["readings"].is_array()) {
      return Bad("must be an object with 'readings'", at);
    }
    fingerprints::LocateScan scan;
    if (s.contains("t_ns")) {
      if (!s["t_ns"].is_number_integer()) {
        return Bad("must be an integer (ns)", at + ".t_ns");
      }
      scan.t_ns = s["t_ns"].get<int64_t>();
    }
    total += s["readings"].size();
    if (total > kMaxReadings) {
      return Bad("at most " + std::to_string(kMaxReadings) + " readings",
                 prefix + "scans");
    }
    const json& readings = s["readings"];
    for (size_t j = 0; j < readings.size(); ++j) {
      const auto where = [&] {
        return at + ".readings[" + std::to_string(j) + "]";
      };
      RFS_ASSIGN_OR_RETURN(auto reading, ParseReading(readings[j], where));
      scan.readings.push_back(std::move(reading));
    }
    scans.push_back(std::move(scan));
  }
  size_t readings = 0;
  for (const auto& s : scans) readings += s.readings.size();
  if (readings == 0) return Bad("has no readings", prefix + "scans");
  return scans;
}

}  // namespace

StatusOr<fingerprints::LocateQuery> ParseLocateQuery(
    const json& body, std::string_view prefix_view) {
  const std::string prefix(prefix_view);
  if (!body.is_object()) {
    return Bad("must be a JSON object {\"map\", \"method\", \"readings\"}",
               prefix.empty() ? "body" : prefix.substr(0, prefix.size() - 1));
  }
  fingerprints::LocateQuery q;
  for (const auto& [k, v] : body.items()) {
    if (k != "map" && k != "map_id" && k != "method" && k != "readings" &&
        k != "scans" && k != "device" && k != "align_offset") {
      return Bad("unknown field '" + k +
                     "'; a query has map, method, readings (or scans), "
                     "device, align_offset",
                 prefix + k);
    }
  }
  RFS_RETURN_IF_ERROR(ParseQueryOptions(body, prefix, q));
  const bool has_readings = body.contains("readings");
  const bool has_scans = body.contains("scans");
  if (has_readings == has_scans) {
    return Bad("a query has either 'readings' or 'scans'",
               prefix + (has_scans ? "scans" : "readings"));
  }
  if (has_readings) {
    RFS_ASSIGN_OR_RETURN(q.scans,
                         ParseReadingsByTime(body["readings"], prefix));
  } else {
    RFS_ASSIGN_OR_RETURN(q.scans, ParseScans(body["scans"], prefix));
  }
  return q;
}

namespace {

// A number of the parsed document as the JSON document's get<double>() gives
// it; false for anything else (a big integer, a string).
bool NumberOf(simdjson::dom::element e, double& out) {
  switch (e.type()) {
    case simdjson::dom::element_type::DOUBLE:
      out = e.get_double().value_unsafe();
      return true;
    case simdjson::dom::element_type::INT64:
      out = static_cast<double>(e.get_int64().value_unsafe());
      return true;
    case simdjson::dom::element_type::UINT64:
      out = static_cast<double>(e.get_uint64().value_unsafe());
      return true;
    default:
      return false;
  }
}

// A signal level in dBm, within the document path's bounds.
bool LevelOf(simdjson::dom::element e, double& out) {
  double v = 0;
  if (!NumberOf(e, v) || !std::isfinite(v) || v < -150 || v > 0) return false;
  out = v;
  return true;
}

// A map id as the document path takes it: a non-empty string or an
// integer within int64.
std::optional<std::string> CommonMapId(simdjson::dom::element value) {
  std::string_view text;
  int64_t id = 0;
  uint64_t uid = 0;
  if (value.get_string().get(text) == simdjson::SUCCESS) {
    if (text.empty()) return std::nullopt;
    return std::string(text);
  }
  if (value.get_int64().get(id) == simdjson::SUCCESS) return std::to_string(id);
  if (value.get_uint64().get(uid) == simdjson::SUCCESS &&
      uid <= static_cast<uint64_t>(INT64_MAX)) {
    return std::to_string(uid);
  }
  return std::nullopt;
}

// The top-level fields of a common body: map (or map_id), method and
// device into `q`, and the readings array. False on any other field, a
// field twice or a value the document path would refuse.
bool CommonTopFields(simdjson::dom::object top,
                     fingerprints::LocateQuery& q,
                     simdjson::dom::array& readings) {
  bool have_map = false, have_method = false, have_readings = false;
  for (auto field : top) {
    if (field.key == "map" || field.key == "map_id") {
      // Both, or one twice: the document's rules decide.
      if (have_map) return false;
      have_map = true;
      q.map_id = CommonMapId(field.value);
      if (!q.map_id) return false;
    } else if (field.key == "method") {
      if (have_method) return false;
      have_method = true;
      std::string_view text;
      if (field.value.get_string().get(text) != simdjson::SUCCESS ||
          !fingerprint::ParseMethod(text).ok()) {
        return false;
      }
      q.method = std::string(text);
    } else if (field.key == "device") {
      std::string_view text;
      if (q.device || field.value.get_string().get(text) != simdjson::SUCCESS ||
          !ValidDevice(text)) {
        return false;
      }
      q.device = std::string(text);
    } else if (field.key == "readings") {
      if (have_readings) return false;
      have_readings = true;
      if (field.value.get_array().get(readings) != simdjson::SUCCESS) {
        return false;
      }
    } else {
      return false;
    }
  }
  return have_readings;
}

struct TimedReading {
  int64_t t_ns = 0;
  fingerprints::LocateReading reading;
};

// One reading of a common body; nullopt for anything outside the valid
// form, and for a key twice (the document keeps the last: leave that to
// it).
std::optional<TimedReading> CommonReading(simdjson::dom::element r) {
  simdjson::dom::object o;
  if (r.get_object().get(o) != simdjson::SUCCESS) return std::nullopt;
  TimedReading out;
  fingerprints::LocateReading& reading = out.reading;
  int seen = 0;
  for (auto field : o) {
    int bit = 0;
    if (field.key == "bssid") {
      bit = 1;
      std::string_view text;
      if (field.value.get_string().get(text) != simdjson::SUCCESS) {
        return std::nullopt;
      }
      auto bssid = Bssid::Parse(text);
      if (!bssid.ok()) return std::nullopt;
      reading.bssid = bssid->ToString();
    } else if (field.key == "rssi_dbm") {
      bit = 2;
      if (!LevelOf(field.value, reading.rssi_dbm)) return std::nullopt;
    } else if (field.key == "t") {
      bit = 4;
      double v = 0;
      if (!NumberOf(field.value, v) || !std::isfinite(v) ||
          std::abs(v) > 1e10) {
        return std::nullopt;
      }
      out.t_ns = std::llround(v * 1e9);
    } else if (field.key == "noise_dbm") {
      bit = 8;
      double v = 0;
      if (!LevelOf(field.value, v)) return std::nullopt;
      reading.noise_dbm = v;
    } else if (field.key == "ssid") {
      bit = 16;  // Any value, as the document path takes it.
    } else if (field.key == "freq_mhz") {
      bit = 32;
    } else {
      return std::nullopt;
    }
    if (seen & bit) return std::nullopt;
    seen |= bit;
  }
  if ((seen & 3) != 3) return std::nullopt;  // bssid and rssi_dbm required.
  return out;
}

// Reads {"map": ..., "method": ..., "readings": [{...}, ...]} with simdjson
// (a tenth of nlohmann's time on a 300-reading body). False on anything
// outside that common, valid form: the caller then takes the document path,
// which reports the precise error, so this path only has to be right for
// valid bodies, and gives the same query there.
bool ParseCommonLocateBody(std::string_view body,
                           fingerprints::LocateQuery& q) {
  thread_local simdjson::dom::parser parser;
  simdjson::dom::element doc;
  if (parser.parse(body.data(), body.size()).get(doc) != simdjson::SUCCESS) {
    return false;
  }
  simdjson::dom::object top;
  if (doc.get_object().get(top) != simdjson::SUCCESS) return false;
  simdjson::dom::array readings;
  if (!CommonTopFields(top, q, readings) || readings.size() == 0 ||
      readings.size() > kMaxReadings) {
    return false;
  }
  std::map<int64_t, fingerprints::LocateScan> by_time;
  for (simdjson::dom::element r : readings) {
    std::optional<TimedReading> timed = CommonReading(r);
    if (!timed) return false;
    auto& scan = by_time[timed->t_ns];
    scan.t_ns = timed->t_ns;
    scan.readings.push_back(std::move(timed->reading));
  }
  for (auto& [t, scan] : by_time) q.scans.push_back(std::move(scan));
  return true;
}

}  // namespace

StatusOr<fingerprints::LocateQuery> ParseLocateQueryText(
    std::string_view body) {
  {
    fingerprints::LocateQuery q;
    if (ParseCommonLocateBody(body, q)) return q;
  }
  const json doc = json::parse(body.begin(), body.end(), nullptr, false);
  if (doc.is_discarded()) {
    return Bad("the body must be a JSON object {\"map\", \"readings\"}",
               "body");
  }
  return ParseLocateQuery(doc);
}

json LocateResultJson(const fingerprints::LocateResult& r) {
  json matches = json::array();
  for (const auto& m : r.top_matches) {
    matches.push_back({{"x_m", m.x_m},
                       {"y_m", m.y_m},
                       {"building", m.building ? json(*m.building) : json()},
                       {"floor", m.floor ? json(*m.floor) : json()},
                       {"score", m.score},
                       {"weight", m.weight}});
  }
  json out = {
      {"map_id", r.map_id},
      {"method", r.method},
      {"position", {{"x_m", r.x_m}, {"y_m", r.y_m}, {"frame", r.frame}}},
      {"building", r.building ? json(*r.building) : json()},
      {"building_confidence", r.building_confidence},
      {"floor", r.floor ? json(*r.floor) : json()},
      {"floor_confidence", r.floor_confidence},
      {"uncertainty_m", r.uncertainty_m},
      {"top_matches", std::move(matches)},
      {"scans", r.scans},
      {"aps_heard", r.aps_heard},
      {"aps_unknown", r.aps_unknown},
  };
  if (r.latitude_deg && r.longitude_deg) {
    out["latitude_deg"] = *r.latitude_deg;
    out["longitude_deg"] = *r.longitude_deg;
  }
  if (r.calibration) out["calibration"] = CalibrationJson(*r.calibration);
  return out;
}

json CalibrationJson(const fingerprints::LocateResult::Calibration& c) {
  return {{"device", c.device},
          {"offset_db", c.offset_db},
          {"gain", c.gain},
          {"calibrated", c.calibrated},
          {"queries", c.queries}};
}

FingerprintApi::FingerprintApi(DbPool& pool,
                               jobs::JobRunner& runner,
                               std::shared_ptr<FingerprintService> service)
    : pool_(pool), runner_(runner), service_(std::move(service)) {}

namespace {

void BadRequest(http::Exchange& ex, std::string message, std::string field) {
  ex.Error(400,
           http::code::kInvalidArgument,
           std::move(message),
           {{"field", field.empty() ? json(nullptr) : json(field)}});
}

// A Status as a response; an InvalidArgument's context is the field.
void Fail(http::Exchange& ex, const Status& s) {
  if (s.code() == StatusCode::kInvalidArgument) {
    return BadRequest(ex, std::string(s.message()), std::string(s.context()));
  }
  ex.StatusError(s);
}

json MapRecordJson(const storage::FingerprintMapRecord& r) {
  const std::string id = std::to_string(r.id);
  json summary = json::parse(r.summary_json, nullptr, false);
  return {{"id", id},
          {"name", r.name},
          {"survey_id", r.survey_id.value()},
          {"run_id", r.run ? json(r.run->value()) : json()},
          {"frame", r.frame},
          {"state", storage::JobStateName(r.state)},
          {"job_id", r.job ? json(r.job->value()) : json()},
          {"site_count", r.site_count},
          {"ap_count", r.ap_count},
          {"version", std::to_string(r.version)},
          {"created_at", Rfc3339(r.created_at)},
          {"statistics", summary.is_discarded() ? json::object() : summary},
          {"url", "/api/v1/fingerprint-maps/" + id}};
}

}  // namespace

void FingerprintApi::CreateMap(http::Exchange& ex) {
  const json body = json::parse(ex.body, nullptr, false);
  if (body.is_discarded() || !body.is_object()) {
    return BadRequest(ex, "the body must be a JSON object {\"run_id\": N}", "");
  }
  for (const auto& [k, v] : body.items()) {
    if (k != "run_id" && k != "name" && k != "options") {
      return BadRequest(
          ex, "unknown field '" + k + "'; a map has run_id, name, options", k);
    }
  }
  if (!body.contains("run_id") || !body["run_id"].is_number_integer() ||
      body["run_id"].get<int64_t>() <= 0) {
    return BadRequest(ex, "must be a run id", "run_id");
  }
  std::string name;
  if (body.contains("name")) {
    if (!body["name"].is_string() || body["name"].get<std::string>().empty() ||
        body["name"].get<std::string>().size() > 200) {
      return BadRequest(ex, "must be a string of 1 to 200 characters", "name");
    }
    name = body["name"].get<std::string>();
  }
  json options = json::object();
  if (body.contains("options")) {
    if (!body["options"].is_object()) {
      return BadRequest(ex, "must be an object", "options");
    }
    options = body["options"];
  }
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  auto enqueued = EnqueueFingerprintMap(lease->db(),
                                        RunId(body["run_id"].get<int64_t>()),
                                        name,
                                        options,
                                        ex.principal.token_key,
                                        Now());
  if (!enqueued.ok()) {
    const Status& s = enqueued.status();
    if (s.code() == StatusCode::kInvalidArgument) {
      return BadRequest(ex,
                        std::string(s.message()),
                        s.context().empty()
                            ? std::string("options")
                            : "options." + std::string(s.context()));
    }
    return ex.StatusError(s);
  }
  runner_.Notify();
  auto record = storage::FingerprintStore(lease->db()).Find(enqueued->map_id);
  if (!record.ok() || !record->has_value()) {
    return ex.StatusError(record.ok() ? InternalError("the map vanished")
                                      : record.status());
  }
  json out = {
      {"fingerprint_map", MapRecordJson(**record)},
      {"job",
       {{"id", enqueued->job.value()},
        {"url", "/api/v1/jobs/" + std::to_string(enqueued->job.value())}}}};
  ex.res.set_header(
      "Location",
      "/api/v1/fingerprint-maps/" + std::to_string(enqueued->map_id));
  ex.Json(202, out);
}

void FingerprintApi::Combine(http::Exchange& ex) {
  const json body = json::parse(ex.body, nullptr, false);
  if (body.is_discarded() || !body.is_object()) {
    return BadRequest(
        ex, "the body must be a JSON object {\"maps\": [...]}", "");
  }
  static const std::set<std::string> kKeys = {"maps",
                                              "name",
                                              "weighting",
                                              "weights",
                                              "half_life_days",
                                              "merge_radius_m"};
  for (const auto& [k, v] : body.items()) {
    if (!kKeys.contains(k)) {
      return BadRequest(ex,
                        "unknown field '" + k +
                            "'; a combination has maps, name, weighting, "
                            "weights, half_life_days, merge_radius_m",
                        k);
    }
  }
  if (!body.contains("maps") || !body["maps"].is_array() ||
      body["maps"].size() < 2 || body["maps"].size() > 32) {
    return BadRequest(ex, "must list 2 to 32 map ids", "maps");
  }
  std::vector<std::shared_ptr<const LoadedMap>> inputs;
  for (size_t i = 0; i < body["maps"].size(); ++i) {
    const json& m = body["maps"][i];
    const std::string at = "maps[" + std::to_string(i) + "]";
    const std::string id = m.is_string() ? m.get<std::string>()
                           : m.is_number_integer()
                               ? std::to_string(m.get<int64_t>())
                               : std::string();
    auto loaded = id.empty() ? nullptr : service_->Find(id);
    if (!loaded) return BadRequest(ex, "no fingerprint map '" + id + "'", at);
    inputs.push_back(std::move(loaded));
  }
  fingerprint::CombineOptions o;
  if (body.contains("weighting")) {
    const json& w = body["weighting"];
    if (w == "age") {
      o.weighting = fingerprint::CombineWeighting::kAge;
    } else if (w == "chosen") {
      o.weighting = fingerprint::CombineWeighting::kChosen;
    } else {
      return BadRequest(ex, "must be age or chosen", "weighting");
    }
  }
  if (body.contains("weights")) {
    if (!body["weights"].is_array()) {
      return BadRequest(ex, "must be an array of numbers", "weights");
    }
    for (size_t i = 0; i < body["weights"].size(); ++i) {
      if (!body["weights"][i].is_number()) {
        return BadRequest(
            ex, "must be a number", "weights[" + std::to_string(i) + "]");
      }
      o.weights.push_back(body["weights"][i].get<double>());
    }
  }
  for (auto [key, target] : {std::pair{"half_life_days", &o.half_life_days},
                             std::pair{"merge_radius_m", &o.merge_radius_m}}) {
    if (!body.contains(key)) continue;
    if (!body[key].is_number()) return BadRequest(ex, "must be a number", key);
    *target = body[key].get<double>();
  }
  std::optional<std::string> name;
  if (body.contains("name")) {
    if (!body["name"].is_string())
      return BadRequest(ex, "must be a string", "name");
    name = body["name"].get<std::string>();
  }
  std::vector<StoredMap> stored;
  for (const auto& in : inputs)
    stored.push_back({in->record, in->localizer.map()});
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  auto id = CombineStoredMaps(lease->db(), stored, o, name, Now());
  if (!id.ok()) return Fail(ex, id.status());
  if (Status s = service_->Refresh(); !s.ok()) return ex.StatusError(s);
  auto record = storage::FingerprintStore(lease->db()).Find(*id);
  if (!record.ok() || !record->has_value()) {
    return ex.StatusError(record.ok() ? InternalError("the map vanished")
                                      : record.status());
  }
  ex.res.set_header("Location",
                    "/api/v1/fingerprint-maps/" + std::to_string(*id));
  ex.Json(201, {{"fingerprint_map", MapRecordJson(**record)}});
}

void FingerprintApi::Changes(http::Exchange& ex) {
  const std::string id = ex.PathParam(1);
  auto after = service_->Find(id);
  if (!after) {
    return ex.Error(404,
                    http::code::kNotFound,
                    "no fingerprint map '" + id + "'",
                    {{"map", id}});
  }
  const auto before_id = ex.Query("before");
  if (!before_id || before_id->empty()) {
    return BadRequest(ex, "give the earlier map as ?before=ID", "before");
  }
  auto before = service_->Find(*before_id);
  if (!before) {
    return BadRequest(ex, "no fingerprint map '" + *before_id + "'", "before");
  }
  fingerprint::ChangeOptions o;
  if (auto t = ex.Query("shift_threshold_db")) {
    char* end = nullptr;
    o.shift_threshold_db = std::strtod(t->c_str(), &end);
    if (t->empty() || *end != '\0') {
      return BadRequest(ex, "must be a number (dB)", "shift_threshold_db");
    }
  }
  auto report = fingerprint::CompareMaps(
      before->localizer.map(), after->localizer.map(), o);
  if (!report.ok()) return Fail(ex, report.status());
  json changes = json::array();
  for (const auto& c : report->changes) {
    changes.push_back({{"bssid", c.bssid.ToString()},
                       {"ssid", c.ssid},
                       {"kind", fingerprint::ApChangeKindName(c.kind)},
                       {"rms_shift_db", c.rms_shift_db},
                       {"median_shift_db", c.median_shift_db},
                       {"pairs_before", c.pairs_before},
                       {"pairs_after", c.pairs_after},
                       {"pairs_both", c.pairs_both}});
  }
  ex.Json(200,
          {{"before", before->info.id},
           {"after", after->info.id},
           {"matched_pairs", report->matched_pairs},
           {"aps_compared", report->aps_compared},
           {"changes", std::move(changes)},
           {"text", report->ToString()}});
}

void FingerprintApi::Track(http::Exchange& ex) {
  const json body = json::parse(ex.body, nullptr, false);
  if (body.is_discarded() || !body.is_object()) {
    return BadRequest(ex,
                      "the body must be a JSON object {\"map\", \"method\", "
                      "\"windows\": [{\"readings\": [...]}]}",
                      "");
  }
  for (const auto& [k, v] : body.items()) {
    if (k != "map" && k != "method" && k != "windows" && k != "speed_mps" &&
        k != "device" && k != "align_offset") {
      return BadRequest(ex,
                        "unknown field '" + k +
                            "'; a track has map, method, windows, "
                            "speed_mps, device, align_offset",
                        k);
    }
  }
  if (!body.contains("windows") || !body["windows"].is_array() ||
      body["windows"].empty() || body["windows"].size() > kMaxWindows) {
    return BadRequest(
        ex,
        "must be an array of 1 to " + std::to_string(kMaxWindows) + " windows",
        "windows");
  }
  LocateRequest request;
  json head = json::object();
  for (const char* key : {"map", "method", "device", "align_offset"}) {
    if (body.contains(key)) head[key] = body[key];
  }
  for (size_t i = 0; i < body["windows"].size(); ++i) {
    const std::string prefix = "windows[" + std::to_string(i) + "].";
    json w = body["windows"][i];
    if (!w.is_object()) return BadRequest(ex, "must be an object", prefix);
    for (const auto& [k, v] : head.items()) w[k] = v;
    auto q = ParseLocateQuery(w, prefix);
    if (!q.ok()) return Fail(ex, q.status());
    auto scans = ScansFromReadings(q->scans);
    if (!scans.ok()) return Fail(ex, scans.status());
    if (i == 0) {
      request.map_id = q->map_id;
      request.method = *fingerprint::ParseMethod(q->method);
      request.device = q->device;
      request.align_offset = q->align_offset;
    }
    request.windows.push_back(std::move(*scans));
  }
  fingerprint::TrackerOptions options;
  if (body.contains("speed_mps")) {
    if (!body["speed_mps"].is_number() || body["speed_mps"].get<double>() < 0 ||
        body["speed_mps"].get<double>() > 50) {
      return BadRequest(ex, "must be a speed in m/s (0 to 50)", "speed_mps");
    }
    options.speed_mps = body["speed_mps"].get<double>();
  }
  auto answers = service_->Track(request, options);
  if (!answers.ok()) {
    if (answers.status().code() == StatusCode::kNotFound) {
      return BadRequest(ex, std::string(answers.status().message()), "map");
    }
    return Fail(ex, answers.status());
  }
  json estimates = json::array();
  for (const auto& a : *answers) {
    estimates.push_back(LocateResultJson(ToLocateResult(a)));
  }
  ex.Json(200, {{"estimates", std::move(estimates)}});
}

void FingerprintApi::DeviceCalibration(http::Exchange& ex) {
  const std::string device = ex.PathParam(1);
  if (!ValidDevice(device)) {
    return BadRequest(
        ex, "must be a device name of 1 to 128 printable characters", "device");
  }
  if (ex.req.method == "DELETE") {
    service_->ResetCalibration(device);
    ex.res.status = 204;
    return;
  }
  const DeviceCalibrationInfo info = service_->Calibration(device);
  const auto& c = info.state;
  json out = CalibrationJson({device,
                              c.correction.offset_db,
                              c.correction.gain,
                              c.calibrated,
                              c.queries});
  out["pairs"] = c.pairs;
  out["gain_fitted"] = c.gain_fitted;
  out["floor_dbm"] =
      c.correction.floor_dbm ? json(*c.correction.floor_dbm) : json();
  ex.Json(200, {{"calibration", std::move(out)}});
}

void FingerprintApi::AddRoutes(http::HttpServer& server) {
  const auth::ScopeSet analyst{storage::TokenScope::kAnalyst};
  const auth::ScopeSet locate{storage::TokenScope::kLocate,
                              storage::TokenScope::kAnalyst};
  auto add = [&](const char* method,
                 const char* path,
                 const auth::ScopeSet& scopes,
                 void (FingerprintApi::*f)(http::Exchange&)) {
    server.Add({method,
                path,
                scopes,
                [this, f](http::Exchange& ex) { (this->*f)(ex); },
                nullptr});
  };
  add("POST", "/api/v1/fingerprint-maps", analyst, &FingerprintApi::CreateMap);
  add("POST",
      "/api/v1/fingerprint-maps/combine",
      analyst,
      &FingerprintApi::Combine);
  add("GET",
      "/api/v1/fingerprint-maps/{id}/changes",
      analyst,
      &FingerprintApi::Changes);
  add("POST", "/api/v1/track", locate, &FingerprintApi::Track);
  add("GET",
      "/api/v1/devices/{device}/calibration",
      locate,
      &FingerprintApi::DeviceCalibration);
  add("DELETE",
      "/api/v1/devices/{device}/calibration",
      locate,
      &FingerprintApi::DeviceCalibration);
}

}  // namespace rfs::server::fingerprints
