#include "cli/app.h"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <string>

#include "cli/commands.h"
#include "core/version.h"

namespace rfs::cli {

int ExitCodeFor(const Status& status) {
  switch (status.code()) {
    case StatusCode::kOk:
      return kExitOk;
    case StatusCode::kInvalidArgument:
    case StatusCode::kDataLoss:
    case StatusCode::kAlreadyExists:
    case StatusCode::kResourceExhausted:
      return kExitInvalidInput;
    case StatusCode::kNotFound:
      return kExitNotFound;
    default:
      return kExitFailure;
  }
}

int RunCli(int argc, char** argv) {
  CLI::App app{
      "rfsurvey: the workbench and map server for robots that survey the WiFi "
      "of buildings.\n"
      "Ingests survey bundles, reconstructs the robot's path (wheel odometry, "
      "RGB-D odometry,\n"
      "DP-SLAM, QR landmark pose graphs), builds WiFi fingerprint maps and "
      "serves them over HTTP.",
      "rfsurvey"};
  app.require_subcommand(0, 1);
  const std::string version = std::string("rfsurvey ") +
                              std::string(VersionString()) + " (commit " +
                              std::string(GitCommit()) + ")";
  app.set_version_flag(
      "--version", version, "Print the version and the git commit, then exit");

  CommandRegistry registry(app);
  RegisterAllCommands(registry);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "rfsurvey: error: %s\n\n", e.what());
    // Usage of the innermost subcommand that was reached, so the hint fits what
    // was typed.
    const CLI::App* scope = &app;
    while (!scope->get_subcommands().empty())
      scope = scope->get_subcommands().front();
    std::fprintf(stderr, "%s", scope->help().c_str());
    return kExitUsage;
  }

  if (app.get_subcommands().empty()) {
    std::fprintf(stdout, "%s", app.help().c_str());
    return kExitOk;
  }
  try {
    return registry.RunSelected();
  } catch (const std::exception& e) {
    // Commands return Status; an exception here comes from third-party code and
    // is a bug to report.
    std::fprintf(stderr, "rfsurvey: error: internal: %s\n", e.what());
    return kExitFailure;
  }
}

}  // namespace rfs::cli
