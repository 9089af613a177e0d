#include "server/api/run_variants.h"

namespace rfs::server::api {

Status RunVariantRegistry::Register(RunVariant variant) {
  if (variant.name.empty() || variant.job_kind.empty() || !variant.validate) {
    return InvalidArgumentError(
        "a run variant needs a name, a job kind and a validator");
  }
  const std::string name = variant.name;
  if (!variants_.emplace(name, std::move(variant)).second) {
    return AlreadyExistsError("run variant '" + name +
                              "' is already registered");
  }
  return Status::Ok();
}

const RunVariant* RunVariantRegistry::Find(std::string_view name) const {
  auto it = variants_.find(name);
  return it == variants_.end() ? nullptr : &it->second;
}

std::vector<std::string> RunVariantRegistry::Names() const {
  std::vector<std::string> out;
  for (const auto& [name, v] : variants_) out.push_back(name);
  return out;
}

}  // namespace rfs::server::api
