#ifndef RFS_CORE_OPTIONS_H_
#define RFS_CORE_OPTIONS_H_

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <nlohmann/json_fwd.hpp>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "core/status.h"
#include "core/time.h"

namespace rfs {

// One description per option of an algorithm or a variant: its name in a run
// spec, type, unit, default, range or choices and a one-line doc. Validation,
// the JSON a spec is read from and written back to, and the option tables the
// API serves are all derived from it, so an option is added in one place.

enum class OptionType { kNumber, kInteger, kBool, kString };
std::string_view OptionTypeName(OptionType type);

using OptionValue = std::variant<double, int64_t, bool, std::string>;

inline constexpr double kUnbounded = 1e300;

// The value -1 of an option marked `input_default`: "the default of the input
// the run reads" (a laser log's or a depth survey's), applied by leaving the
// field as the run's input-specific defaults set it.
inline constexpr double kInputDefault = -1;

struct OptionInfo {
  std::string name;  // Dotted names nest: "tinyslam.cell_size_m".
  OptionType type = OptionType::kNumber;
  std::string unit;  // "m", "rad", "deg", "s", "dB"; empty for counts.
  OptionValue default_value;
  double min = -kUnbounded;  // Inclusive bounds for numbers and integers.
  double max = kUnbounded;
  std::vector<std::string> choices;  // For strings; empty: any.
  std::string doc;
  bool input_default = false;
};

// What Add() takes besides the name and the field.
struct OptionSpec {
  std::string unit;
  double min = -kUnbounded;
  double max = kUnbounded;
  std::string doc;
  bool input_default = false;
  // The option is field * to_option, and sets field = value * from_option
  // (an angle kept in radians, offered in degrees).
  double to_option = 1;
  double from_option = 1;
};

// Effective values, one per option, in the list's order.
using OptionValues = std::vector<OptionValue>;

// The type-erased side of a schema: what the API, the CLI and the run store
// need, without the options struct.
class OptionList {
 public:
  std::span<const OptionInfo> info() const { return info_; }
  size_t size() const { return info_.size(); }

  // The effective values of `options` (a JSON object, possibly nested): every
  // option missing from it at its default. kInvalidArgument with the option's
  // dotted name as context for an unknown option (listing the known ones), a
  // wrong type, a value out of range or not among the choices.
  StatusOr<OptionValues> Parse(const nlohmann::json& options) const;
  // The nested object Parse reads back to the same values.
  nlohmann::json Write(const OptionValues& values) const;
  // [{"name", "type", "unit", "default", "min", "max", "choices",
  // "description"}], the form a client builds.
  nlohmann::json Describe() const;
  // kInvalidArgument naming the option and the bad value.
  Status Check(size_t index, const OptionValue& value) const;
  // The defaults, in order.
  OptionValues Defaults() const;

  // This list followed by `more`'s options (a derived variant's table).
  OptionList Concat(const OptionList& more) const;

 protected:
  std::vector<OptionInfo> info_;
};

// Binds each option to a field of T. `Field` is a callable returning a
// reference to the field of a T& and a const T& (RFS_OPTION_FIELD).
template <typename T>
class OptionSchema : public OptionList {
 public:
  explicit OptionSchema(T defaults = T{}) : defaults_(std::move(defaults)) {}

  template <typename Field>
  OptionSchema& Add(std::string name, Field field, OptionSpec spec);
  // A string option over a fixed set of names.
  template <typename Field>
  OptionSchema& AddChoice(std::string name,
                          Field field,
                          std::vector<std::string> choices,
                          std::string doc);
  // An enum offered by name: {{"odometry", Kind::kOdometry}, ...}.
  template <typename Field, typename E>
  OptionSchema& AddEnum(std::string name,
                        Field field,
                        std::vector<std::pair<std::string, E>> names,
                        std::string doc);

  // Every option of `sub`, on the member `field` of T; with a prefix, named
  // "prefix.name" (a nested object in JSON).
  template <typename Field, typename U>
  OptionSchema& Include(Field field, const OptionSchema<U>& sub) {
    return Include("", field, sub);
  }
  template <typename Field, typename U>
  OptionSchema& Include(std::string_view prefix,
                        Field field,
                        const OptionSchema<U>& sub);

  // Drops the named options (a variant that sets those fields itself).
  OptionSchema& Exclude(std::initializer_list<std::string_view> names);

  // Marks input_default every option whose value differs between `a` and
  // `b` (the defaults for two kinds of input), appending doc(a's, b's value)
  // to its doc: such an option is left at the input's default unless a run
  // spec sets it.
  OptionSchema& MarkInputDefaults(
      const T& a,
      const T& b,
      const std::function<std::string(const OptionValue&, const OptionValue&)>&
          doc);

  const T& defaults() const { return defaults_; }

  // Sets every described field of `out` from `values` (Parse's), from
  // `offset` on when this schema's options follow another's (Concat), except
  // input-default options left at kInputDefault.
  void Apply(const OptionValues& values, T& out, size_t offset = 0) const {
    for (size_t i = 0; i < setters_.size(); ++i) {
      const OptionValue& v = values.at(offset + i);
      if (info_[i].input_default && IsInputDefault(v)) continue;
      setters_[i](out, v);
    }
  }
  // The defaults with `options` applied.
  StatusOr<T> Read(const nlohmann::json& options) const {
    RFS_ASSIGN_OR_RETURN(OptionValues values, Parse(options));
    T out = defaults_;
    Apply(values, out);
    return out;
  }
  OptionValues ValuesOf(const T& o) const {
    OptionValues out;
    for (const auto& get : getters_) out.push_back(get(o));
    return out;
  }
  // Every described field within its range or choices; the error's context
  // is "context.option" ("DpSlamOptions.particles") when `context` is given.
  Status Validate(const T& o, std::string_view context = {}) const {
    for (size_t i = 0; i < getters_.size(); ++i) {
      Status s = Check(i, getters_[i](o));
      if (!s.ok()) {
        return context.empty()
                   ? s
                   : Status(s.code(),
                            s.message(),
                            std::string(context) + "." + s.context());
      }
    }
    return Status::Ok();
  }

 private:
  static bool IsInputDefault(const OptionValue& v) {
    if (const double* d = std::get_if<double>(&v)) return *d == kInputDefault;
    if (const int64_t* i = std::get_if<int64_t>(&v)) return *i == kInputDefault;
    return false;
  }
  template <typename Field>
  void Bind(OptionInfo info, Field field, double to, double from);

  template <typename U>
  friend class OptionSchema;

  T defaults_;
  std::vector<std::function<OptionValue(const T&)>> getters_;
  std::vector<std::function<void(T&, const OptionValue&)>> setters_;
};

// AddEnum's names from the enum's own name function:
// EnumNames({Kind::kA, Kind::kB}, KindName).
template <typename E, typename NameFn>
std::vector<std::pair<std::string, E>> EnumNames(
    std::initializer_list<E> values, NameFn name) {
  std::vector<std::pair<std::string, E>> out;
  for (E e : values) out.emplace_back(std::string(name(e)), e);
  return out;
}

// The field accessor Add() takes: RFS_OPTION_FIELD(tinyslam.cell_size_m).
#define RFS_OPTION_FIELD(path) \
  [](auto& o) -> auto& { return o.path; }

template <typename T>
template <typename Field>
void OptionSchema<T>::Bind(OptionInfo info,
                           Field field,
                           double to,
                           double from) {
  using F = std::remove_cvref_t<decltype(field(std::declval<T&>()))>;
  if constexpr (std::is_same_v<F, bool>) {
    info.type = OptionType::kBool;
    getters_.push_back([field](const T& o) { return OptionValue(field(o)); });
    setters_.push_back(
        [field](T& o, const OptionValue& v) { field(o) = std::get<bool>(v); });
  } else if constexpr (std::is_same_v<F, Duration>) {
    // A span of time is offered in seconds (name the option "..._s").
    info.type = OptionType::kNumber;
    getters_.push_back([field, to](const T& o) {
      return OptionValue(static_cast<double>(field(o).ns()) / 1e9 * to);
    });
    setters_.push_back([field, from](T& o, const OptionValue& v) {
      field(o) = Duration::FromSeconds(std::get<double>(v) * from);
    });
  } else if constexpr (std::is_integral_v<F>) {
    info.type = OptionType::kInteger;
    getters_.push_back([field](const T& o) {
      return OptionValue(static_cast<int64_t>(field(o)));
    });
    setters_.push_back([field](T& o, const OptionValue& v) {
      field(o) = static_cast<F>(std::get<int64_t>(v));
    });
  } else if constexpr (std::is_floating_point_v<F>) {
    info.type = OptionType::kNumber;
    getters_.push_back([field, to](const T& o) {
      const double x = field(o);
      return OptionValue(to == 1 ? x : x * to);
    });
    setters_.push_back([field, from](T& o, const OptionValue& v) {
      const double x = std::get<double>(v);
      field(o) = static_cast<F>(from == 1 ? x : x * from);
    });
  } else {
    static_assert(std::is_same_v<F, std::string>,
                  "an option is a bool, an integer, a number, a Duration or "
                  "a string (AddEnum for enums)");
    info.type = OptionType::kString;
    getters_.push_back([field](const T& o) { return OptionValue(field(o)); });
    setters_.push_back([field](T& o, const OptionValue& v) {
      field(o) = std::get<std::string>(v);
    });
  }
  info.default_value = getters_.back()(defaults_);
  if (info.input_default) {
    if (info.type == OptionType::kInteger) {
      info.default_value = static_cast<int64_t>(kInputDefault);
    } else {
      info.default_value = kInputDefault;
    }
  }
  info_.push_back(std::move(info));
}

template <typename T>
template <typename Field>
OptionSchema<T>& OptionSchema<T>::Add(std::string name,
                                      Field field,
                                      OptionSpec spec) {
  OptionInfo info;
  info.name = std::move(name);
  info.unit = std::move(spec.unit);
  info.min = spec.min;
  info.max = spec.max;
  info.doc = std::move(spec.doc);
  info.input_default = spec.input_default;
  Bind(std::move(info), field, spec.to_option, spec.from_option);
  return *this;
}

template <typename T>
template <typename Field>
OptionSchema<T>& OptionSchema<T>::AddChoice(std::string name,
                                            Field field,
                                            std::vector<std::string> choices,
                                            std::string doc) {
  OptionInfo info;
  info.name = std::move(name);
  info.choices = std::move(choices);
  info.doc = std::move(doc);
  Bind(std::move(info), field, 1, 1);
  return *this;
}

template <typename T>
template <typename Field, typename E>
OptionSchema<T>& OptionSchema<T>::AddEnum(
    std::string name,
    Field field,
    std::vector<std::pair<std::string, E>> names,
    std::string doc) {
  OptionInfo info;
  info.name = std::move(name);
  info.type = OptionType::kString;
  info.doc = std::move(doc);
  for (const auto& [n, e] : names) info.choices.push_back(n);
  getters_.push_back([field, names](const T& o) {
    for (const auto& [n, e] : names) {
      if (field(o) == e) return OptionValue(n);
    }
    return OptionValue(std::string("?"));
  });
  setters_.push_back([field, names](T& o, const OptionValue& v) {
    for (const auto& [n, e] : names) {
      if (std::get<std::string>(v) == n) field(o) = e;
    }
  });
  info.default_value = getters_.back()(defaults_);
  info_.push_back(std::move(info));
  return *this;
}

template <typename T>
template <typename Field, typename U>
OptionSchema<T>& OptionSchema<T>::Include(std::string_view prefix,
                                          Field field,
                                          const OptionSchema<U>& sub) {
  for (size_t i = 0; i < sub.size(); ++i) {
    getters_.push_back(
        [field, get = sub.getters_[i]](const T& o) { return get(field(o)); });
    setters_.push_back([field, set = sub.setters_[i]](
                           T& o, const OptionValue& v) { set(field(o), v); });
    OptionInfo info = sub.info_[i];
    if (!prefix.empty()) info.name = std::string(prefix) + "." + info.name;
    if (!info.input_default) info.default_value = getters_.back()(defaults_);
    info_.push_back(std::move(info));
  }
  return *this;
}

template <typename T>
OptionSchema<T>& OptionSchema<T>::Exclude(
    std::initializer_list<std::string_view> names) {
  for (std::string_view name : names) {
    for (size_t i = 0; i < info_.size(); ++i) {
      if (info_[i].name != name) continue;
      info_.erase(info_.begin() + i);
      getters_.erase(getters_.begin() + i);
      setters_.erase(setters_.begin() + i);
      break;
    }
  }
  return *this;
}

template <typename T>
OptionSchema<T>& OptionSchema<T>::MarkInputDefaults(
    const T& a,
    const T& b,
    const std::function<std::string(const OptionValue&, const OptionValue&)>&
        doc) {
  for (size_t i = 0; i < info_.size(); ++i) {
    const OptionValue va = getters_[i](a);
    const OptionValue vb = getters_[i](b);
    OptionInfo& info = info_[i];
    if (va == vb) continue;
    // -1 must be outside the range for it to mean "the input's default".
    if (info.min <= kInputDefault || (info.type != OptionType::kNumber &&
                                      info.type != OptionType::kInteger)) {
      throw std::logic_error("option " + info.name +
                             " has a default per input but cannot take -1");
    }
    info.input_default = true;
    info.doc += doc(va, vb);
    if (info.type == OptionType::kInteger) {
      info.default_value = static_cast<int64_t>(kInputDefault);
    } else {
      info.default_value = kInputDefault;
    }
  }
  return *this;
}

}  // namespace rfs

#endif  // RFS_CORE_OPTIONS_H_
