#include "core/options.h"

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

namespace rfs {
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

nlohmann::json ToJson(const OptionValue& v) {
  return std::visit([](const auto& x) { return nlohmann::json(x); }, v);
}

std::string Dump(const OptionValue& v) { return ToJson(v).dump(); }

// The JSON value as the option's type; kInvalidArgument when it is not one.
StatusOr<OptionValue> FromJson(const OptionInfo& info,
                               const nlohmann::json& v) {
  const auto wrong = [&] {
    return InvalidArgumentError(
        "must be a " + std::string(OptionTypeName(info.type)) + ": " + v.dump(),
        info.name);
  };
  switch (info.type) {
    case OptionType::kBool:
      if (!v.is_boolean()) return wrong();
      return OptionValue(v.get<bool>());
    case OptionType::kString:
      if (!v.is_string()) return wrong();
      return OptionValue(v.get<std::string>());
    case OptionType::kInteger:
      if (!v.is_number_integer()) return wrong();
      if (v.is_number_unsigned() &&
          v.get<uint64_t>() > static_cast<uint64_t>(INT64_MAX)) {
        return InvalidArgumentError("out of range: " + v.dump(), info.name);
      }
      return OptionValue(v.get<int64_t>());
    case OptionType::kNumber:
      if (!v.is_number()) return wrong();
      return OptionValue(v.get<double>());
  }
  return wrong();
}

}  // namespace

std::string_view OptionTypeName(OptionType type) {
  switch (type) {
    case OptionType::kNumber:
      return "number";
    case OptionType::kInteger:
      return "integer";
    case OptionType::kBool:
      return "boolean";
    case OptionType::kString:
      return "string";
  }
  return "?";
}

Status OptionList::Check(size_t index, const OptionValue& value) const {
  const OptionInfo& info = info_[index];
  if (const std::string* s = std::get_if<std::string>(&value)) {
    if (info.choices.empty()) return Status::Ok();
    std::string list;
    for (const std::string& c : info.choices) {
      if (c == *s) return Status::Ok();
      list += (list.empty() ? "" : ", ") + c;
    }
    return InvalidArgumentError("'" + *s + "' is not one of " + list,
                                info.name);
  }
  if (std::holds_alternative<bool>(value)) return Status::Ok();
  const double x = std::holds_alternative<double>(value)
                       ? std::get<double>(value)
                       : static_cast<double>(std::get<int64_t>(value));
  if (info.input_default && x == kInputDefault) return Status::Ok();
  if (!std::isfinite(x) || x < info.min || x > info.max) {
    return InvalidArgumentError(
        "out of range [" + nlohmann::json(info.min).dump() + ", " +
            nlohmann::json(info.max).dump() + "]: " + Dump(value),
        info.name);
  }
  return Status::Ok();
}

StatusOr<OptionValues> OptionList::Parse(const nlohmann::json& options) const {
  if (!options.is_object()) {
    return InvalidArgumentError("the options must be a JSON object");
  }
  std::map<std::string, const nlohmann::json*> given;
  Flatten(options, "", given);
  std::map<std::string_view, size_t> by_name;
  for (size_t i = 0; i < info_.size(); ++i) by_name[info_[i].name] = i;
  for (const auto& [name, value] : given) {
    if (by_name.contains(name)) continue;
    std::string known;
    for (const OptionInfo& o : info_) {
      known += (known.empty() ? "" : ", ") + o.name;
    }
    return InvalidArgumentError("unknown option (this variant has: " +
                                    (known.empty() ? "none" : known) + ")",
                                name);
  }
  OptionValues out;
  out.reserve(info_.size());
  for (size_t i = 0; i < info_.size(); ++i) {
    auto it = given.find(info_[i].name);
    if (it == given.end()) {
      out.push_back(info_[i].default_value);
    } else {
      RFS_ASSIGN_OR_RETURN(OptionValue v, FromJson(info_[i], *it->second));
      out.push_back(std::move(v));
    }
    RFS_RETURN_IF_ERROR(Check(i, out.back()));
  }
  return out;
}

nlohmann::json OptionList::Write(const OptionValues& values) const {
  nlohmann::json out = nlohmann::json::object();
  for (size_t i = 0; i < info_.size() && i < values.size(); ++i) {
    Put(out, info_[i].name, ToJson(values[i]));
  }
  return out;
}

nlohmann::json OptionList::Describe() const {
  nlohmann::json out = nlohmann::json::array();
  for (const OptionInfo& s : info_) {
    nlohmann::json o = {{"name", s.name},
                        {"type", OptionTypeName(s.type)},
                        {"default", ToJson(s.default_value)},
                        {"description", s.doc}};
    if (!s.unit.empty()) o["unit"] = s.unit;
    const auto bound = [&](double b) {
      return s.type == OptionType::kInteger && std::abs(b) < 9e18
                 ? nlohmann::json(static_cast<int64_t>(b))
                 : nlohmann::json(b);
    };
    if (s.type == OptionType::kNumber || s.type == OptionType::kInteger) {
      if (s.min > -kUnbounded) o["min"] = bound(s.min);
      if (s.max < kUnbounded) o["max"] = bound(s.max);
    }
    if (!s.choices.empty()) o["choices"] = s.choices;
    if (s.input_default) o["input_default"] = kInputDefault;
    out.push_back(std::move(o));
  }
  return out;
}

OptionValues OptionList::Defaults() const {
  OptionValues out;
  for (const OptionInfo& o : info_) out.push_back(o.default_value);
  return out;
}

OptionList OptionList::Concat(const OptionList& more) const {
  OptionList out = *this;
  out.info_.insert(out.info_.end(), more.info_.begin(), more.info_.end());
  return out;
}

}  // namespace rfs
