#ifndef RFS_SERVER_TESTING_SEEDED_DATA_DIR_H_
#define RFS_SERVER_TESTING_SEEDED_DATA_DIR_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/ids.h"
#include "core/records.h"
#include "core/status.h"
#include "fingerprint/fingerprint_map.h"
#include "fingerprint/testing/synthetic.h"

namespace rfs::server::testing {

// A data directory a server can answer from at once: a bearer token of
// each scope, a tiny synthetic survey and synthetic fingerprint maps, stored
// as the server stores them.
struct SeededDataDir {
  std::filesystem::path path;
  std::string admin_token;
  std::string upload_token;
  std::string analyst_token;
  std::string locate_token;
  SurveyId survey;
  // The radio the maps and query windows come from: 100 APs over
  // 100 m x 60 m, every AP heard in every scan.
  fingerprint::testing::SyntheticRadio radio;
  std::vector<std::string> map_ids;  // One per entry of `sites`.
  std::vector<fingerprint::FingerprintMap> maps;
};

// Creates `dir` (which must not hold a database yet) with the contents
// above: one grid map per entry of `sites`.
StatusOr<SeededDataDir> SeedDataDir(const std::filesystem::path& dir,
                                    const std::vector<int>& sites);

// Windows of three scans at random places of the radio's area (a phone's
// last 3 s), from `seed`.
std::vector<std::vector<WifiScan>> QueryWindows(
    const fingerprint::testing::SyntheticRadio& radio,
    int count,
    uint64_t seed);

// The body of POST /api/v1/locate for a window.
std::string LocateBody(const std::string& map_id,
                       const std::vector<WifiScan>& window,
                       const std::string& method = "kl");

}  // namespace rfs::server::testing

#endif  // RFS_SERVER_TESTING_SEEDED_DATA_DIR_H_
