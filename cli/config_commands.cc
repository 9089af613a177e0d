// rfsurvey config check / example: serve's config file without starting a
// server.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "cli/app.h"
#include "cli/commands.h"
#include "cli/config_file.h"
#include "cli/serve_options.h"

namespace rfs::cli {

void RegisterConfigCommands(CommandRegistry& registry) {
  CLI::App* group = registry.AddGroup(
      "config",
      "The config file of `rfsurvey serve` (TOML; every serve flag is a key): "
      "check one, or print one documenting every key");

  struct CheckArgs {
    std::filesystem::path file;
  };
  auto check = std::make_shared<CheckArgs>();
  CLI::App* c = registry.Add(
      group,
      "check",
      "Check a config file as `serve --config FILE` would at start (keys, "
      "values, TLS files, the data directory given), without starting",
      [check]() -> int {
        CLI::App scratch;
        ServeArgs args;
        AddServeOptions(&scratch, args);
        auto applied = ApplyConfigFile(
            scratch, check->file, /*given=*/{}, ServeFileRefusedKeys());
        if (!applied.ok()) return ReportError(applied.status());
        auto resolved = ResolveServeArgs(args);
        if (!resolved.ok()) {
          return ReportError(
              resolved.status().WithContext(check->file.string()));
        }
        std::printf("%s: ok (%d keys; %s, listen %s)\n",
                    check->file.string().c_str(),
                    *applied,
                    resolved->store.Describe().c_str(),
                    args.listen.c_str());
        return kExitOk;
      });
  c->add_option("file", check->file, "The config file")->required();

  auto example = std::make_shared<ServeArgs>();
  CLI::App* e = registry.AddReading(
      group,
      "example",
      "Print a config file that documents every key with its default; serve "
      "flags given here are written as settings (config example --data "
      "/var/lib/rfsurvey)",
      [](CLI::App& command) -> int {
        std::fputs(ExampleConfig(command,
                                 "rfsurvey serve --config FILE. Every key "
                                 "is a flag of serve without its dashes. "
                                 "Check it with `rfsurvey config check "
                                 "FILE`; SIGHUP rereads log-level.",
                                 ServeFileRefusedKeys())
                       .c_str(),
                   stdout);
        return kExitOk;
      });
  AddServeOptions(e, *example);
}

}  // namespace rfs::cli
