#ifndef RFS_SERVER_RUNS_OPTIONS_H_
#define RFS_SERVER_RUNS_OPTIONS_H_

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace rfs::server::runs {

// One option of a pipeline variant. Names with dots nest: "tinyslam.sigma_xy"
// is options["tinyslam"]["sigma_xy"] in a run spec.
struct OptionSpec {
  enum class Type { kNumber, kInteger, kBool, kString };
  std::string name;
  Type type = Type::kNumber;
  nlohmann::json default_value;
  double min = -1e300;  // Inclusive bounds for numbers and integers.
  double max = 1e300;
  std::vector<std::string> choices;  // For strings; empty: any.
  std::string description;
};

// The options a variant accepts, validated as data so that the API, the CLI
// and the viewer's form share one definition.
class OptionTable {
 public:
  explicit OptionTable(std::vector<OptionSpec> specs);

  // The effective options: `options` (an object, possibly nested) checked
  // against the table with every missing option at its default.
  // kInvalidArgument with the option's dotted name as context for an unknown
  // option, a wrong type or a value out of range.
  StatusOr<nlohmann::json> Validate(const nlohmann::json& options) const;
  // [{"name", "type", "default", "min", "max", "choices", "description"}].
  nlohmann::json Describe() const;

  // Reads an effective option (after Validate) by dotted name.
  static const nlohmann::json& Get(const nlohmann::json& effective,
                                   std::string_view name);

 private:
  std::vector<OptionSpec> specs_;
};

}  // namespace rfs::server::runs

#endif  // RFS_SERVER_RUNS_OPTIONS_H_
