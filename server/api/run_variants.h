#ifndef RFS_SERVER_API_RUN_VARIANTS_H_
#define RFS_SERVER_API_RUN_VARIANTS_H_

#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace rfs::server::api {

// A SLAM pipeline variant a run may name ("odometry", "rgbd+qr", ...). The
// variants of this build are registered by server/runs (RegisterRunKinds)
// with the "run" job kind that computes them.
struct RunVariant {
  std::string name;
  std::string description;
  // The job kind that runs it (registered in the JobKindRegistry too).
  std::string job_kind;
  // Checks the spec's "options" and returns the effective options (defaults
  // filled in), which are stored with the run so it can be reproduced.
  // kInvalidArgument with the offending option as context.
  std::function<StatusOr<nlohmann::json>(const nlohmann::json& options)>
      validate;
  // The options it takes, for clients that build a form: [{"name", "type",
  // "default", "min", "max", "choices", "description"}].
  nlohmann::json options = nlohmann::json::array();
};

// Not thread-safe: register before the server starts.
class RunVariantRegistry {
 public:
  // kInvalidArgument without a name, job kind or validator; kAlreadyExists
  // for a name taken.
  Status Register(RunVariant variant);
  const RunVariant* Find(std::string_view name) const;
  std::vector<std::string> Names() const;

 private:
  std::map<std::string, RunVariant, std::less<>> variants_;
};

}  // namespace rfs::server::api

#endif  // RFS_SERVER_API_RUN_VARIANTS_H_
