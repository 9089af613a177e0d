#include "cli/config_file.h"

// toml++ reports errors as values, not exceptions; header-only.
#define TOML_EXCEPTIONS 0
#include <toml++/toml.h>

#include <algorithm>
#include <charconv>
#include <fstream>
#include <sstream>
#include <vector>

namespace rfs::cli {
namespace {

std::string Where(const std::filesystem::path& file,
                  const toml::source_region& at,
                  std::string_view key = {}) {
  std::string out = file.string() + ":" + std::to_string(at.begin.line);
  if (!key.empty()) out += ": " + std::string(key);
  return out;
}

// The option whose long name is `name`, or null.
CLI::Option* FindLongOption(CLI::App& command, const std::string& name) {
  for (CLI::Option* opt : command.get_options()) {
    const auto& names = opt->get_lnames();
    if (std::find(names.begin(), names.end(), name) != names.end()) return opt;
  }
  return nullptr;
}

size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t above = row[j];
      row[j] = std::min({row[j] + 1,
                         row[j - 1] + 1,
                         diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

// "; did you mean KEY?" for the nearest key within three edits.
std::string Suggestion(const CLI::App& command,
                       const std::string& name,
                       const std::set<std::string>& refused) {
  std::string best;
  size_t best_distance = 4;
  for (const CLI::Option* opt : command.get_options()) {
    for (const std::string& candidate : opt->get_lnames()) {
      if (refused.count(candidate) != 0) continue;
      const size_t d = EditDistance(name, candidate);
      if (d < best_distance) {
        best_distance = d;
        best = candidate;
      }
    }
  }
  return best.empty() ? "" : "; did you mean " + best + "?";
}

bool IsTextOption(const CLI::Option& opt) {
  return opt.get_type_name().rfind("TEXT", 0) == 0;
}
bool IsFlag(const CLI::Option& opt) { return opt.get_type_size_max() == 0; }
bool IsRepeatable(const CLI::Option& opt) {
  return opt.get_items_expected_max() > 1;
}

std::string ShortestDouble(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

// One TOML scalar as the text the option would have been typed with.
StatusOr<std::string> ScalarInput(const CLI::Option& opt,
                                  const toml::node& node) {
  if (IsFlag(opt)) {
    if (const auto* b = node.as_boolean()) return b->get() ? "true" : "false";
    return InvalidArgumentError("expects true or false");
  }
  if (const auto* s = node.as_string()) return s->get();
  if (IsTextOption(opt)) {
    return InvalidArgumentError("expects a string (in double quotes)");
  }
  if (const auto* i = node.as_integer()) return std::to_string(i->get());
  if (const auto* f = node.as_floating_point()) return ShortestDouble(f->get());
  return InvalidArgumentError("expects a number");
}

StatusOr<std::vector<std::string>> Inputs(const CLI::Option& opt,
                                          const toml::node& node) {
  std::vector<std::string> inputs;
  if (const auto* array = node.as_array()) {
    if (!IsRepeatable(opt)) {
      return InvalidArgumentError("takes one value, not an array");
    }
    for (const toml::node& element : *array) {
      if (element.is_array() || element.is_table()) {
        return InvalidArgumentError("an array of values, not of arrays");
      }
      RFS_ASSIGN_OR_RETURN(std::string input, ScalarInput(opt, element));
      inputs.push_back(std::move(input));
    }
    return inputs;
  }
  RFS_ASSIGN_OR_RETURN(std::string input, ScalarInput(opt, node));
  inputs.push_back(std::move(input));
  return inputs;
}

StatusOr<std::string> ReadText(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) {
    return NotFoundError("no such config file", file.string());
  }
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in.good() && !in.eof()) {
    return IoError("cannot read the config file", file.string());
  }
  return text.str();
}

std::string TomlString(std::string_view text) {
  std::string out = "\"";
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", u);
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

bool IsNumber(const std::string& text) {
  if (text.empty()) return false;
  double v = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
  return r.ec == std::errc() && r.ptr == text.data() + text.size();
}

// A value as TOML: strings quoted, numbers and booleans bare.
std::string TomlValue(const CLI::Option& opt, const std::string& value) {
  if (IsFlag(opt)) return value == "true" || value == "1" ? "true" : "false";
  if (!IsTextOption(opt) && IsNumber(value)) return value;
  return TomlString(value);
}

std::string TomlValues(const CLI::Option& opt,
                       const std::vector<std::string>& values) {
  if (!IsRepeatable(opt)) {
    return TomlValue(opt, values.empty() ? std::string() : values.front());
  }
  std::string out = "[";
  for (size_t i = 0; i < values.size(); ++i) {
    if (i > 0) out += ", ";
    out += TomlValue(opt, values[i]);
  }
  return out + "]";
}

// `text` as "# " comment lines of at most 100 characters.
std::string Comment(std::string_view text) {
  std::string out;
  std::string line = "#";
  std::istringstream words{std::string(text)};
  for (std::string word; words >> word;) {
    if (line.size() + 1 + word.size() > 100 && line != "#") {
      out += line + "\n";
      line = "#";
    }
    line += " " + word;
  }
  return out + line + "\n";
}

}  // namespace

std::set<std::string> GivenOptions(const CLI::App& command) {
  std::set<std::string> given;
  for (const CLI::Option* opt : command.get_options()) {
    if (opt->count() > 0 && !opt->get_lnames().empty()) {
      given.insert(opt->get_lnames().front());
    }
  }
  return given;
}

StatusOr<int> ApplyConfigFile(CLI::App& command,
                              const std::filesystem::path& file,
                              const std::set<std::string>& given,
                              const std::set<std::string>& refused) {
  RFS_ASSIGN_OR_RETURN(const std::string text, ReadText(file));
  toml::parse_result parsed = toml::parse(text, file.string());
  if (!parsed) {
    const toml::parse_error& e = parsed.error();
    return InvalidArgumentError(std::string(e.description()),
                                Where(file, e.source()));
  }
  int applied = 0;
  for (auto&& [key, node] : parsed.table()) {
    const std::string name(key.str());
    const std::string where = Where(file, key.source(), name);
    if (node.is_table()) {
      return InvalidArgumentError(
          "a table; every key sits at the top level of the file", where);
    }
    CLI::Option* opt =
        refused.count(name) != 0 ? nullptr : FindLongOption(command, name);
    if (opt == nullptr) {
      return InvalidArgumentError(
          "unknown key" + Suggestion(command, name, refused), where);
    }
    auto inputs = Inputs(*opt, node);
    if (!inputs.ok()) return inputs.status().WithContext(where);
    if (given.count(name) != 0) continue;  // The command line wins.
    try {
      opt->clear();
      opt->add_result(*inputs);
      opt->run_callback();
    } catch (const CLI::Error& e) {
      return InvalidArgumentError(e.what(), where);
    }
    ++applied;
  }
  return applied;
}

std::string ExampleConfig(const CLI::App& command,
                          std::string_view title,
                          const std::set<std::string>& refused) {
  std::string out = Comment(title);
  out += Comment(
      "A flag given on the command line overrides its key. Commented-out "
      "keys show their defaults.");
  std::string group;
  for (const CLI::Option* opt : command.get_options()) {
    if (opt->get_lnames().empty()) continue;
    const std::string& name = opt->get_lnames().front();
    if (refused.count(name) != 0) continue;
    if (opt->get_group() != group) {
      group = opt->get_group();
      out += "\n# --- " + group + " ---\n";
    }
    out += "\n" + Comment(opt->get_description());
    if (opt->count() > 0) {
      out += name + " = " + TomlValues(*opt, opt->results()) + "\n";
      continue;
    }
    const std::string def = opt->get_default_str();
    if (def.empty() && !IsRepeatable(*opt)) {
      out += "# " + name + " =\n";  // No default: the description says.
      continue;
    }
    std::vector<std::string> values;
    if (!def.empty()) values.push_back(def);
    out += "# " + name + " = " + TomlValues(*opt, values) + "\n";
  }
  return out;
}

}  // namespace rfs::cli
