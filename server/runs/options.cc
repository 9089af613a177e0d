#include "server/runs/options.h"

#include <cmath>
#include <map>

namespace rfs::server::runs {
namespace {

void Flatten(const nlohmann::json& j,
             const std::string& prefix,
             std::map<std::string, const nlohmann::json*>& out) {
  for (const auto& [key, value] : j.items()) {
    const std::string name = prefix.empty() ? key : prefix + "." + key;
    if (value.is_object()) {
      Flatten(value, name, out);
    } else {
      out[name] = &value;
    }
  }
}

std::string_view TypeName(OptionSpec::Type t) {
  switch (t) {
    case OptionSpec::Type::kNumber:
      return "number";
    case OptionSpec::Type::kInteger:
      return "integer";
    case OptionSpec::Type::kBool:
      return "boolean";
    case OptionSpec::Type::kString:
      return "string";
  }
  return "?";
}

void Put(nlohmann::json& root, std::string_view name, nlohmann::json value) {
  nlohmann::json* node = &root;
  size_t pos = 0;
  while (true) {
    const size_t dot = name.find('.', pos);
    if (dot == std::string_view::npos) {
      (*node)[std::string(name.substr(pos))] = std::move(value);
      return;
    }
    node = &(*node)[std::string(name.substr(pos, dot - pos))];
    pos = dot + 1;
  }
}

Status Check(const OptionSpec& spec, const nlohmann::json& v) {
  const auto wrong = [&] {
    return InvalidArgumentError(
        "must be a " + std::string(TypeName(spec.type)) + ": " + v.dump(),
        spec.name);
  };
  switch (spec.type) {
    case OptionSpec::Type::kBool:
      if (!v.is_boolean()) return wrong();
      return Status::Ok();
    case OptionSpec::Type::kString:
      if (!v.is_string()) return wrong();
      if (!spec.choices.empty()) {
        const std::string s = v.get<std::string>();
        std::string list;
        for (const auto& c : spec.choices) {
          if (c == s) return Status::Ok();
          list += (list.empty() ? "" : ", ") + c;
        }
        return InvalidArgumentError("'" + s + "' is not one of " + list,
                                    spec.name);
      }
      return Status::Ok();
    case OptionSpec::Type::kInteger:
      if (!v.is_number_integer()) return wrong();
      break;
    case OptionSpec::Type::kNumber:
      if (!v.is_number()) return wrong();
      break;
  }
  const double x = v.get<double>();
  if (!std::isfinite(x) || x < spec.min || x > spec.max) {
    return InvalidArgumentError(
        "out of range [" + nlohmann::json(spec.min).dump() + ", " +
            nlohmann::json(spec.max).dump() + "]: " + v.dump(),
        spec.name);
  }
  return Status::Ok();
}

}  // namespace

OptionTable::OptionTable(std::vector<OptionSpec> specs)
    : specs_(std::move(specs)) {}

StatusOr<nlohmann::json> OptionTable::Validate(
    const nlohmann::json& options) const {
  if (!options.is_object()) {
    return InvalidArgumentError("the options must be a JSON object");
  }
  std::map<std::string, const nlohmann::json*> given;
  Flatten(options, "", given);
  std::map<std::string_view, const OptionSpec*> by_name;
  for (const OptionSpec& s : specs_) by_name[s.name] = &s;
  for (const auto& [name, value] : given) {
    if (!by_name.contains(name)) {
      std::string known;
      for (const OptionSpec& s : specs_) {
        known += (known.empty() ? "" : ", ") + s.name;
      }
      return InvalidArgumentError(
          "unknown option (this variant has: " +
              (known.empty() ? std::string("none") : known) + ")",
          name);
    }
  }
  nlohmann::json effective = nlohmann::json::object();
  for (const OptionSpec& s : specs_) {
    auto it = given.find(s.name);
    const nlohmann::json& v = it == given.end() ? s.default_value : *it->second;
    RFS_RETURN_IF_ERROR(Check(s, v));
    Put(effective, s.name, v);
  }
  return effective;
}

nlohmann::json OptionTable::Describe() const {
  nlohmann::json out = nlohmann::json::array();
  for (const OptionSpec& s : specs_) {
    nlohmann::json o = {{"name", s.name},
                        {"type", TypeName(s.type)},
                        {"default", s.default_value},
                        {"description", s.description}};
    if (s.type == OptionSpec::Type::kNumber ||
        s.type == OptionSpec::Type::kInteger) {
      if (s.min > -1e300) o["min"] = s.min;
      if (s.max < 1e300) o["max"] = s.max;
    }
    if (!s.choices.empty()) o["choices"] = s.choices;
    out.push_back(std::move(o));
  }
  return out;
}

const nlohmann::json& OptionTable::Get(const nlohmann::json& effective,
                                       std::string_view name) {
  const nlohmann::json* node = &effective;
  size_t pos = 0;
  while (true) {
    const size_t dot = name.find('.', pos);
    const std::string key(name.substr(
        pos,
        dot == std::string_view::npos ? std::string_view::npos : dot - pos));
    node = &node->at(key);
    if (dot == std::string_view::npos) return *node;
    pos = dot + 1;
  }
}

}  // namespace rfs::server::runs
