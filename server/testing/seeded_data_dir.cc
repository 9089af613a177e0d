#include "server/testing/seeded_data_dir.h"

#include <nlohmann/json.hpp>
#include <random>

#include "core/time.h"
#include "ingest/ingest.h"
#include "ingest/testing/synthetic_bundle.h"
#include "server/auth/auth.h"
#include "server/fingerprints/map_codec.h"
#include "storage/data_dir.h"
#include "storage/fingerprint_store.h"

namespace rfs::server::testing {

namespace fp = fingerprint;

StatusOr<SeededDataDir> SeedDataDir(const std::filesystem::path& dir,
                                    const std::vector<int>& sites) {
  SeededDataDir out;
  out.path = dir;
  out.radio = fp::testing::RandomRadio(100, 100, 60, 5);
  out.radio.sensitivity_dbm = -150;  // Every AP heard: 100 per scan.
  RFS_ASSIGN_OR_RETURN(storage::DataDir data,
                       storage::DataDir::Open(dir, /*create=*/true));
  const auto token = [&](const char* name,
                         storage::TokenScope scope) -> StatusOr<std::string> {
    RFS_ASSIGN_OR_RETURN(auth::CreatedToken t,
                         auth::CreateToken(data.db(), name, scope));
    return t.secret;
  };
  RFS_ASSIGN_OR_RETURN(out.admin_token,
                       token("admin", storage::TokenScope::kAdmin));
  RFS_ASSIGN_OR_RETURN(out.upload_token,
                       token("robot", storage::TokenScope::kUpload));
  RFS_ASSIGN_OR_RETURN(out.analyst_token,
                       token("analyst", storage::TokenScope::kAnalyst));
  RFS_ASSIGN_OR_RETURN(out.locate_token,
                       token("phone", storage::TokenScope::kLocate));

  // The maps belong to a survey (a foreign key): a tiny synthetic one.
  ingest::testing::SyntheticOptions o;
  o.frames = 2;
  o.survey_id = "seeded";
  const auto bundle = dir / "seed.tar";
  RFS_RETURN_IF_ERROR(ingest::testing::WriteSyntheticBundle(
      ingest::testing::MakeSyntheticSurvey(o), bundle));
  ingest::IngestOptions io;
  io.spool_dir = data.spool_dir();
  io.now = Now();
  ingest::ValidationReport report;
  RFS_ASSIGN_OR_RETURN(
      ingest::IngestResult ingested,
      ingest::IngestBundle(bundle, data.db(), data.frames(), io, report));
  std::filesystem::remove(bundle);
  out.survey = ingested.survey.id;

  storage::FingerprintStore store(data.db());
  for (int n : sites) {
    fp::FingerprintMap map = fp::testing::GridMap(out.radio, n, 100, 60, 20, 9);
    storage::NewFingerprintMap m;
    m.survey_id = out.survey;
    m.name = std::to_string(n) + " sites";
    RFS_ASSIGN_OR_RETURN(const int64_t id, store.Insert(m, Now()));
    storage::FingerprintMapContent c;
    c.cbor = fingerprints::EncodeMapCbor(map);
    c.site_count = n;
    c.ap_count = static_cast<int64_t>(out.radio.aps_m.size());
    RFS_RETURN_IF_ERROR(store.SaveContent(id, c, Now()));
    out.map_ids.push_back(std::to_string(id));
    out.maps.push_back(std::move(map));
  }
  return out;
}

std::vector<std::vector<WifiScan>> QueryWindows(
    const fp::testing::SyntheticRadio& radio, int count, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(0, 100), y(0, 60);
  std::vector<std::vector<WifiScan>> windows;
  for (int q = 0; q < count; ++q) {
    const Eigen::Vector2d p(x(rng), y(rng));
    std::vector<WifiScan> w;
    for (int k = 0; k < 3; ++k) {
      w.push_back(fp::testing::SyntheticScan(
          radio, Time::FromSeconds(2e9 + q * 10 + k), p, rng));
    }
    windows.push_back(std::move(w));
  }
  return windows;
}

std::string LocateBody(const std::string& map_id,
                       const std::vector<WifiScan>& window,
                       const std::string& method) {
  nlohmann::json readings = nlohmann::json::array();
  for (const auto& s : window) {
    for (const auto& r : s.readings) {
      readings.push_back({{"bssid", r.bssid.ToString()},
                          {"rssi_dbm", r.rssi_dbm},
                          {"t", s.t.seconds()}});
    }
  }
  return nlohmann::json{
      {"map", map_id}, {"method", method}, {"readings", readings}}
      .dump();
}

}  // namespace rfs::server::testing
