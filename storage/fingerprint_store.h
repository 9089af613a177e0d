#ifndef RFS_STORAGE_FINGERPRINT_STORE_H_
#define RFS_STORAGE_FINGERPRINT_STORE_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/ids.h"
#include "core/status.h"
#include "core/time.h"
#include "storage/database.h"
#include "storage/job_store.h"

namespace rfs::storage {

// One row of `fingerprint_maps` (schema v4) without the map itself: a WiFi
// fingerprint map of a survey, built from one of its runs (or combined from
// other maps), and its build job's state.
struct FingerprintMapRecord {
  int64_t id = 0;
  SurveyId survey_id;
  std::optional<RunId> run;  // The run whose trajectory placed the sites.
  std::string name;
  std::string frame;  // "map" or "building": the sites' frame.
  JobState state = JobState::kQueued;
  std::optional<JobId> job;
  std::string options_json = "{}";
  std::string summary_json = "{}";
  int64_t site_count = 0;
  int64_t ap_count = 0;
  int64_t version = 0;  // Grows with every write of the map.
  Time created_at;
  std::optional<Time> finished_at;
  friend bool operator==(const FingerprintMapRecord&,
                         const FingerprintMapRecord&) = default;
};

struct NewFingerprintMap {
  SurveyId survey_id;
  std::optional<RunId> run;
  std::string name;
  std::string frame = "building";
  std::string options_json = "{}";
  std::optional<JobId> job;
};

// What a finished build stores.
struct FingerprintMapContent {
  std::string cbor;  // The encoded map (server/fingerprints/map_codec.h).
  int64_t site_count = 0;
  int64_t ap_count = 0;
  std::string summary_json = "{}";
};

// Fingerprint maps in a Database; holds a reference to `db`; not
// thread-safe, like the Database.
class FingerprintStore {
 public:
  explicit FingerprintStore(Database& db) : db_(db) {}

  // kNotFound for an unknown survey or run; kInvalidArgument for an empty or
  // over-long name or a frame other than map/building.
  StatusOr<int64_t> Insert(const NewFingerprintMap& map, Time now);
  StatusOr<std::optional<FingerprintMapRecord>> Find(int64_t id);
  // Every map, oldest first; only those in `state` when given.
  StatusOr<std::vector<FingerprintMapRecord>> List(
      std::optional<JobState> state = std::nullopt);
  Status SetJob(int64_t id, JobId job);
  Status SetState(int64_t id, JobState state);
  // Writes the map, bumps its version and marks it done.
  Status SaveContent(int64_t id, const FingerprintMapContent& content,
                     Time now);
  // The encoded map; nullopt while it has none. kNotFound for an unknown id.
  StatusOr<std::optional<std::string>> LoadCbor(int64_t id);
  // The greatest version of any map plus their count: a cheap fingerprint
  // of the table, for a server to see that maps changed.
  StatusOr<std::pair<int64_t, int64_t>> ChangeToken();

 private:
  Database& db_;
};

}  // namespace rfs::storage

#endif  // RFS_STORAGE_FINGERPRINT_STORE_H_
