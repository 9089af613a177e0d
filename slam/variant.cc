#include "slam/variant.h"

#include <cstdlib>
#include <utility>

#include "core/streams.h"
#include "slam/variants/variants.h"

namespace rfs::slam {

std::vector<std::string_view> VariantInputs::Names() const {
  std::vector<std::string_view> out;
  SurveyStreams::Visit([&](auto stream) {
    using S = decltype(stream);
    if (Has<S>()) out.push_back(S::kName);
  });
  if (landmarks_) out.push_back("landmarks");
  return out;
}

Status VariantCatalog::Add(Variant variant) {
  if (variant.name.empty() || !variant.run) {
    return InvalidArgumentError("a variant needs a name and a run function");
  }
  if (variants_.contains(variant.name)) {
    return AlreadyExistsError("variant '" + variant.name +
                              "' is already defined");
  }
  std::string name = variant.name;
  variants_.emplace(std::move(name), std::move(variant));
  return Status::Ok();
}

const Variant* VariantCatalog::Find(std::string_view name) const {
  auto it = variants_.find(name);
  return it == variants_.end() ? nullptr : &it->second;
}

std::vector<const Variant*> VariantCatalog::All() const {
  std::vector<const Variant*> out;
  for (const auto& [name, v] : variants_) out.push_back(&v);
  return out;
}

const VariantCatalog& BuiltInVariants() {
  static const VariantCatalog* catalog = [] {
    auto* c = new VariantCatalog;
    for (Variant v : {OdometryVariant(),
                      OdometryBearingVariant(),
                      GroundTruthVariant(),
                      RgbdVariant(),
                      DpSlamVariant(),
                      GraphVariant()}) {
      // A failure is a programmer error: the names are fixed here.
      if (!c->Add(std::move(v)).ok()) std::abort();
    }
    // Every base variant named here also has its `+qr` variant.
    for (const char* base :
         {"odometry", "odometry+bearing", "rgbd", "dpslam", "graph"}) {
      const Variant* b = c->Find(base);
      if (b == nullptr || !c->Add(MakeQrVariant(*b)).ok()) std::abort();
    }
    return c;
  }();
  return *catalog;
}

}  // namespace rfs::slam
