#include "sim/radio.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numbers>

#include "sim/internal/gaussian_field.h"
#include "sim/internal/random.h"
#include "sim/internal/segments.h"

namespace rfs::sim {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kSpeedOfLightMps = 299'792'458.0;
// The shadowing grid reaches this far beyond the walls (APs and receivers
// outside the floor).
constexpr double kFieldMarginM = 12.0;

}  // namespace

Status RadioOptions::Validate() const {
  auto bad = [](const char* field, const char* why) {
    return InvalidArgumentError(why, std::string("radio.") + field);
  };
  if (!(path_loss_exponent >= 1 && path_loss_exponent <= 6))
    return bad("path_loss_exponent", "must be within [1, 6]");
  if (!(min_distance_m > 0 && min_distance_m <= 10))
    return bad("min_distance_m", "must be within (0, 10] m");
  if (!(max_wall_loss_db >= 0 && max_wall_loss_db <= 100))
    return bad("max_wall_loss_db", "must be within [0, 100] dB");
  if (!(shadowing_std_db >= 0 && shadowing_std_db <= 20))
    return bad("shadowing_std_db", "must be within [0, 20] dB");
  if (!(shadowing_cell_m >= 0.1 && shadowing_cell_m <= 5))
    return bad("shadowing_cell_m", "must be within [0.1, 5] m");
  if (!(shadowing_correlation_m >= shadowing_cell_m &&
        shadowing_correlation_m <= 50))
    return bad("shadowing_correlation_m",
               "must be within [shadowing_cell_m, 50] m");
  if (!(temporal_noise_std_db >= 0 && temporal_noise_std_db <= 20))
    return bad("temporal_noise_std_db", "must be within [0, 20] dB");
  if (!(noise_floor_dbm >= -140 && noise_floor_dbm <= -40))
    return bad("noise_floor_dbm", "must be within [-140, -40] dBm");
  if (!(noise_floor_std_db >= 0 && noise_floor_std_db <= 10))
    return bad("noise_floor_std_db", "must be within [0, 10] dB");
  if (!(sensitivity_dbm >= -119 && sensitivity_dbm <= -30))
    return bad("sensitivity_dbm", "must be within [-119, -30] dBm");
  if (!(miss_probability >= 0 && miss_probability < 1))
    return bad("miss_probability", "must be within [0, 1)");
  return Status::Ok();
}

double FreeSpaceLossAt1mDb(int freq_mhz) {
  return 20 *
         std::log10(4 * std::numbers::pi * freq_mhz * 1e6 / kSpeedOfLightMps);
}

StatusOr<RadioModel> RadioModel::Create(const World& world,
                                        std::vector<AccessPoint> access_points,
                                        const RadioOptions& options,
                                        uint64_t environment_seed) {
  RFS_RETURN_IF_ERROR(options.Validate());
  RadioModel m;
  m.walls_ = world.walls;
  m.aps_ = std::move(access_points);
  m.options_ = options;
  const Vector2d lo = world.min_m - Vector2d::Constant(kFieldMarginM);
  const Vector2d hi = world.max_m + Vector2d::Constant(kFieldMarginM);
  for (const AccessPoint& ap : m.aps_) {
    // The field belongs to the AP where it stands: moving it draws a new one.
    const uint64_t key =
        internal::Mix64(ap.bssid.bits()) ^
        internal::Mix64(
            static_cast<uint64_t>(std::llround(ap.position_m.x() * 1000)) * 3 +
            static_cast<uint64_t>(std::llround(ap.position_m.y() * 1000)) * 7 +
            static_cast<uint64_t>(std::llround(ap.position_m.z() * 1000)));
    m.fields_.push_back(internal::MakeShadowingField(
        lo,
        hi,
        options.shadowing_cell_m,
        options.shadowing_correlation_m,
        options.shadowing_std_db,
        internal::StreamSeed(environment_seed, "shadowing", key)));
  }
  return m;
}

double RadioModel::DistanceLossDb(size_t ap, const Vector3d& receiver_m) const {
  const AccessPoint& a = aps_[ap];
  const double d =
      std::max((a.position_m - receiver_m).norm(), options_.min_distance_m);
  return FreeSpaceLossAt1mDb(a.freq_mhz) +
         10 * options_.path_loss_exponent * std::log10(d);
}

double RadioModel::WallLossDb(size_t ap, const Vector2d& receiver_m) const {
  const Vector2d a = aps_[ap].position_m.head<2>();
  double loss = 0;
  for (const Wall& w : walls_) {
    if (internal::CrossesWall(a, receiver_m, w.a_m, w.b_m)) {
      loss += w.attenuation_db;
    }
  }
  return std::min(loss, options_.max_wall_loss_db);
}

double RadioModel::ShadowingDb(size_t ap, const Vector2d& p) const {
  return fields_[ap].At(p);
}

double RadioModel::MeanRssiDbm(size_t ap, const Vector3d& receiver_m) const {
  return aps_[ap].tx_power_dbm - DistanceLossDb(ap, receiver_m) -
         WallLossDb(ap, receiver_m.head<2>()) +
         ShadowingDb(ap, receiver_m.head<2>());
}

WifiScan RadioModel::Scan(Time t,
                          const Vector3d& receiver_m,
                          uint64_t noise_seed,
                          const PhoneModel* phone) const {
  std::vector<double> mean(aps_.size());
  for (size_t i = 0; i < aps_.size(); ++i) mean[i] = MeanRssiDbm(i, receiver_m);
  return ScanFromMeans(t, aps_, mean, options_, noise_seed, phone);
}

Status PhoneModel::Validate() const {
  if (name.empty()) return InvalidArgumentError("needs a name", "phone.name");
  if (!(std::abs(offset_db) <= 40))
    return InvalidArgumentError("must be within [-40, 40] dB",
                                "phone.offset_db");
  if (!(gain >= 0.5 && gain <= 2))
    return InvalidArgumentError("must be within [0.5, 2]", "phone.gain");
  if (!(detection_threshold_dbm >= -119 && detection_threshold_dbm <= -30))
    return InvalidArgumentError("must be within [-119, -30] dBm",
                                "phone.detection_threshold_dbm");
  return Status::Ok();
}

std::vector<PhoneModel> PhoneCatalogue() {
  return {{"phone-a", 0, 1.0, -92},
          {"phone-b", -8, 1.0, -90},
          {"phone-c", 6, 1.05, -94},
          {"phone-d", -3, 1.2, -88},
          {"phone-e", -10, 0.9, -85}};
}

StatusOr<PhoneModel> ParsePhoneModel(std::string_view spec) {
  for (const PhoneModel& p : PhoneCatalogue()) {
    if (p.name == spec) return p;
  }
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const size_t colon = spec.find(':', start);
    parts.emplace_back(spec.substr(start, colon - start));
    if (colon == std::string_view::npos) break;
    start = colon + 1;
  }
  std::string names;
  for (const PhoneModel& p : PhoneCatalogue())
    names += (names.empty() ? "" : ", ") + p.name;
  const auto bad = [&] {
    return InvalidArgumentError("'" + std::string(spec) +
                                    "' is neither a known phone (" + names +
                                    ") nor NAME:OFFSET_DB:GAIN:THRESHOLD_DBM",
                                "phones");
  };
  if (parts.size() != 4) return bad();
  PhoneModel p;
  p.name = parts[0];
  double* fields[] = {&p.offset_db, &p.gain, &p.detection_threshold_dbm};
  for (int i = 0; i < 3; ++i) {
    char* end = nullptr;
    *fields[i] = std::strtod(parts[i + 1].c_str(), &end);
    if (parts[i + 1].empty() || *end != '\0') return bad();
  }
  RFS_RETURN_IF_ERROR(p.Validate());
  return p;
}

WifiScan ScanFromMeans(Time t,
                       const std::vector<AccessPoint>& aps,
                       const std::vector<double>& mean_dbm,
                       const RadioOptions& options,
                       uint64_t noise_seed,
                       const PhoneModel* phone) {
  internal::Rng rng(noise_seed);
  auto quantise = [&](double v) {
    return options.integer_dbm ? std::round(v) : v;
  };
  const double noise =
      std::clamp(quantise(options.noise_floor_dbm +
                          options.noise_floor_std_db * rng.Normal()),
                 -149.0,
                 -1.0);
  const double threshold =
      phone ? phone->detection_threshold_dbm : options.sensitivity_dbm;
  WifiScan scan{t, {}};
  for (size_t i = 0; i < aps.size(); ++i) {
    // Every AP draws its numbers whether heard or not, so one AP's fate never
    // shifts another's noise.
    const double n = rng.Normal();
    const bool lost = rng.Bernoulli(options.miss_probability);
    double rssi = mean_dbm[i] + options.temporal_noise_std_db * n;
    if (phone) rssi = -60 + phone->gain * (rssi + 60) + phone->offset_db;
    rssi = quantise(rssi);
    if (lost || rssi < threshold) continue;
    WifiReading r;
    r.bssid = aps[i].bssid;
    r.ssid = aps[i].ssid;
    r.freq_mhz = aps[i].freq_mhz;
    r.rssi_dbm = std::min(rssi, -1.0);
    if (options.report_noise && !phone) r.noise_dbm = noise;
    scan.readings.push_back(std::move(r));
  }
  return scan;
}

}  // namespace rfs::sim
