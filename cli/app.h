#ifndef RFS_SERVER_CLI_APP_H_
#define RFS_SERVER_CLI_APP_H_

#include "core/status.h"

namespace rfs::cli {

// Exit codes of the rfsurvey command, the same for every subcommand.
enum ExitCode : int {
  kExitOk = 0,
  kExitFailure = 1,  // Internal failure: a bug, the disk, the OS.
  kExitUsage = 2,    // Unknown command, option or argument; usage was printed.
  kExitInvalidInput = 3,  // The input (bundle, file, option value) is invalid;
                          // the report says why.
  kExitNotFound =
      4,  // A named survey, run, file or server resource does not exist.
  kExitUnavailable = 5,  // A server or peer could not be reached.
};

// The exit code that a failed command with this status returns.
int ExitCodeFor(const Status& status);

// Parses the command line, runs the chosen subcommand and returns the process
// exit code. Errors are printed as one line on stderr ("rfsurvey: error: ...").
int RunCli(int argc, char** argv);

}  // namespace rfs::cli

#endif  // RFS_SERVER_CLI_APP_H_
