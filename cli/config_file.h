#ifndef RFS_SERVER_CLI_CONFIG_FILE_H_
#define RFS_SERVER_CLI_CONFIG_FILE_H_

#include <CLI/CLI.hpp>
#include <filesystem>
#include <set>
#include <string>
#include <string_view>

#include "core/status.h"

namespace rfs::cli {

// A command's options as a TOML file: every long option of the command is a
// key of the same name without its dashes (`--head-timeout 10` is
// `head-timeout = 10`), so a flag added to a command is a key of its file
// without a second edit. Keys sit at the top level; there are no tables.

// The options the command line gave (their long names), before a file adds
// to them: what the file must not override, now and on a reload.
std::set<std::string> GivenOptions(const CLI::App& command);

// Applies the keys of `file` to the options of `command` that are not in
// `given`, each running the option's own checks and conversions as if the
// value had been typed (sizes like "64GiB" included). A repeatable option
// takes an array. kInvalidArgument, with context "FILE:LINE: KEY", for a
// TOML syntax error, an unknown key, a table, a value of the wrong TOML type
// (a number for a text option, an array for a single one) or a value the
// option refuses; kNotFound / kIoError when the file cannot be read. Keys in
// `refused` (the option naming the file itself, help) are unknown keys.
// Returns how many keys the file set.
StatusOr<int> ApplyConfigFile(CLI::App& command,
                              const std::filesystem::path& file,
                              const std::set<std::string>& given,
                              const std::set<std::string>& refused);

// A TOML file documenting every key of `command` (but those in `refused`):
// its description and default as comments, grouped under the options'
// groups. Options the command line of `command` gave are written as
// settings, the others commented out at their defaults. `title` opens the
// file as a comment.
std::string ExampleConfig(const CLI::App& command,
                          std::string_view title,
                          const std::set<std::string>& refused);

}  // namespace rfs::cli

#endif  // RFS_SERVER_CLI_CONFIG_FILE_H_
