#ifndef RFS_SERVER_FINGERPRINTS_FINGERPRINT_JOB_H_
#define RFS_SERVER_FINGERPRINTS_FINGERPRINT_JOB_H_

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/ids.h"
#include "core/options.h"
#include "core/status.h"
#include "core/time.h"
#include "fingerprint/map_builder.h"
#include "fingerprint/map_change.h"
#include "server/db_pool.h"
#include "server/fingerprints/fingerprint_service.h"
#include "server/jobs/job_runner.h"
#include "storage/database.h"

namespace rfs::server::fingerprints {

// Fingerprint maps are built by jobs of this kind; params {"map_id": N}.
inline constexpr char kFingerprintMapJobKind[] = "fingerprint-map";

// The options of a map build: the builder's (MapBuilderOptions::Schema) and
// the trajectory that places the sites, `frame` ("auto": building when the
// run is registered, else map).
struct MapBuildOptions {
  fingerprint::MapBuilderOptions builder;
  std::string frame = "auto";
};
const OptionSchema<MapBuildOptions>& MapBuildOptionSchema();

struct EnqueuedMap {
  int64_t map_id = 0;
  JobId job;
};

// Inserts the map row and its job in one transaction. The run must be done
// (kFailedPrecondition otherwise: its trajectory places the sites);
// kNotFound for an unknown run; kInvalidArgument for bad options (context:
// the option's dotted name).
StatusOr<EnqueuedMap> EnqueueFingerprintMap(storage::Database& db,
                                            RunId run,
                                            const std::string& name,
                                            const nlohmann::json& options,
                                            std::optional<int64_t> owner_token,
                                            Time now);

// A stored map and its content.
struct StoredMap {
  storage::FingerprintMapRecord record;
  fingerprint::FingerprintMap map;
};

// Combines stored maps (CombineMaps: several surveys of one floor, or the
// per-floor maps of a campus, each site keeping its building and floor) into
// a new stored map of the newest input's survey and frame, named `name`
// (default "combined ID ID ..."); returns its id. InvalidArgument for maps
// in different frames (naming "maps[i]") and CombineMaps' errors. The
// caller refreshes the service.
StatusOr<int64_t> CombineStoredMaps(storage::Database& db,
                                    const std::vector<StoredMap>& inputs,
                                    const fingerprint::CombineOptions& options,
                                    const std::optional<std::string>& name,
                                    Time now);

// Registers the job kind; a finished build refreshes `service` so the map
// serves at once.
Status RegisterFingerprintJobKind(DbPool& pool,
                                  std::shared_ptr<FingerprintService> service,
                                  jobs::JobKindRegistry& kinds);

}  // namespace rfs::server::fingerprints

#endif  // RFS_SERVER_FINGERPRINTS_FINGERPRINT_JOB_H_
