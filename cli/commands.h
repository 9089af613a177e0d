#ifndef RFS_SERVER_CLI_COMMANDS_H_
#define RFS_SERVER_CLI_COMMANDS_H_

#include <CLI/CLI.hpp>
#include <chrono>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "core/status.h"
#include "storage/store_location.h"

namespace rfs::cli {

// Where modules' commands register themselves. A command is a CLI11 subcommand
// plus the function that runs it; the function returns the process exit code.
class CommandRegistry {
 public:
  explicit CommandRegistry(CLI::App& app) : app_(app) {}

  // Adds `name` under `parent` (the top-level app when null) and returns it so
  // the caller can declare options bound to variables that `run` captures.
  CLI::App* Add(CLI::App* parent,
                const std::string& name,
                const std::string& description,
                std::function<int()> run);
  // As above, for a command whose run reads its own options (a config file
  // applied to them, an example written from them): `run` gets the command.
  CLI::App* AddReading(CLI::App* parent,
                       const std::string& name,
                       const std::string& description,
                       std::function<int(CLI::App&)> run);
  // A command that only groups others ("bundle" in "bundle check").
  CLI::App* AddGroup(const std::string& name, const std::string& description);
  // The group `name` that another module's commands made (so that commands
  // of several modules can share "import" or "eval"), or null.
  CLI::App* FindGroup(const std::string& name);

  // Runs the command that parsing selected; prints the group's help for a bare
  // group.
  int RunSelected();

 private:
  struct Entry {
    CLI::App* command;
    std::function<int()> run;
  };
  CLI::App& app_;
  std::vector<Entry> entries_;
};

// Prints "rfsurvey: error: <status>" on stderr and returns the matching exit
// code.
int ReportError(const Status& status);

// Writes `text` to the file `path`, or to stdout for "-"; kIoError naming the
// path when it cannot.
Status WriteText(const std::string& path, const std::string& text);
// Writes `bytes` to the file `path` ("-" is a file name here); kIoError naming
// the path when it cannot.
Status WriteBytes(const std::string& path, const std::vector<uint8_t>& bytes);

// Progress lines on stderr: one per stage change or 5% step, with the
// seconds since it was made. Thread-safe.
class ProgressPrinter {
 public:
  explicit ProgressPrinter(bool quiet) : quiet_(quiet) {}
  void Report(double fraction, const std::string& stage);

 private:
  const bool quiet_;
  std::mutex mu_;
  int last_pct_ = -100;
  std::string stage_;
  const std::chrono::steady_clock::time_point start_ =
      std::chrono::steady_clock::now();
};

// Adds --data (described by `data_help`), --db, --objects, --s3-endpoint
// and --s3-region, bound to `location` (storage/store_location.h says what
// each means); DataDir::Open checks them together. Every command that reads
// or writes an installation's stores takes its location this way.
void AddStoreFlags(CLI::App* command,
                   storage::StoreLocation& location,
                   const std::string& data_help = "The data directory");

// Each module's commands, in cli/<module>_commands.cc.
void RegisterCoreCommands(CommandRegistry& registry);
void RegisterGraphCommands(CommandRegistry& registry);
void RegisterImportCommands(CommandRegistry& registry);
void RegisterIngestCommands(CommandRegistry& registry);
void RegisterSimCommands(CommandRegistry& registry);
void RegisterSlamCommands(CommandRegistry& registry);
void RegisterCalibrateCommands(CommandRegistry& registry);
void RegisterServerCommands(CommandRegistry& registry);
void RegisterConfigCommands(CommandRegistry& registry);
void RegisterBackupCommands(CommandRegistry& registry);
void RegisterRunCommands(CommandRegistry& registry);
void RegisterExportCommands(CommandRegistry& registry);
void RegisterDemoCommands(CommandRegistry& registry);
void RegisterStoreCommands(CommandRegistry& registry);
// After the import and slam commands: it adds to their "import" and "eval".
void RegisterFingerprintCommands(CommandRegistry& registry);

inline void RegisterAllCommands(CommandRegistry& registry) {
  RegisterCoreCommands(registry);
  RegisterIngestCommands(registry);
  RegisterImportCommands(registry);
  RegisterSimCommands(registry);
  RegisterSlamCommands(registry);
  RegisterCalibrateCommands(registry);
  RegisterServerCommands(registry);
  RegisterConfigCommands(registry);
  RegisterBackupCommands(registry);
  RegisterStoreCommands(registry);
  RegisterRunCommands(registry);
  RegisterDemoCommands(registry);
  RegisterGraphCommands(registry);
  RegisterFingerprintCommands(registry);
}

}  // namespace rfs::cli

#endif  // RFS_SERVER_CLI_COMMANDS_H_
