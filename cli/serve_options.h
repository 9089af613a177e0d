#ifndef RFS_SERVER_CLI_SERVE_OPTIONS_H_
#define RFS_SERVER_CLI_SERVE_OPTIONS_H_

#include <CLI/CLI.hpp>
#include <cstdint>
#include <filesystem>
#include <set>
#include <string>

#include "core/status.h"
#include "server/server.h"

namespace rfs::cli {

// What `rfsurvey serve` is told, as its flags bind it: the server's options
// plus the settings the command itself applies.
struct ServeArgs {
  server::ServerOptions options;
  std::filesystem::path config;  // --config: a TOML file of these flags.
  std::string listen = "127.0.0.1:8080";
  std::string access_log = "-";
  std::string log_level = "info";
  std::string log_format = "auto";
  uint64_t max_chunk_bytes = 64ull << 20;
  uint64_t max_body_bytes = 1ull << 20;
  double shutdown_grace_s = 10;
  uint64_t tile_cache_mb = 64;
};

// Declares every flag of `rfsurvey serve` on `command`, bound to `args`:
// the one list of serve's settings. The config file's keys are these flags
// (config_file.h), and `rfsurvey config check` and `config example` declare
// them on their own commands through this function too.
void AddServeOptions(CLI::App* command, ServeArgs& args);

// The long options of serve that are not keys of its config file: the
// option naming the file, and help.
const std::set<std::string>& ServeFileRefusedKeys();

// The server's options from the flags, checked across flags: a data
// directory given, --tls-cert and --tls-key together, the listen address
// split. kInvalidArgument naming the flag (or key) otherwise.
StatusOr<server::ServerOptions> ResolveServeArgs(const ServeArgs& args);

}  // namespace rfs::cli

#endif  // RFS_SERVER_CLI_SERVE_OPTIONS_H_
