#ifndef RFS_TESTS_TESTING_RUN_COMMAND_H_
#define RFS_TESTS_TESTING_RUN_COMMAND_H_

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

namespace rfs::testing {

struct CommandResult {
  int exit_code =
      -1;  // The process's exit status, or 128 + signal when it was killed.
  bool timed_out = false;
  std::string out;
  std::string err;
};

// Runs argv[0] (a path) with the arguments, without a shell, and collects its
// output. The process is killed when it outlives `timeout`.
CommandResult RunCommand(
    const std::vector<std::string>& argv,
    std::chrono::milliseconds timeout = std::chrono::seconds(60));

// Starts argv[0] (a path) with the arguments, its output thrown away, and
// returns at once with its pid, for a test that kills it.
pid_t SpawnCommand(const std::vector<std::string>& argv);

// build/rfsurvey, from $RFS_BINARY_DIR.
std::filesystem::path RfsurveyBinary();

// `rfsurvey run --data data --survey survey --variant variant` followed by
// `more` (--seed, --options-json ...), through RunCommand.
CommandResult RunVariant(
    const std::filesystem::path& data,
    const std::string& survey,
    const std::string& variant,
    const std::vector<std::string>& more = {},
    std::chrono::milliseconds timeout = std::chrono::seconds(60));

// `rfsurvey upload bundle --server server_url --token token` followed by
// `more` (--chunk-size, --backoff-initial ...), through RunCommand.
CommandResult RunUpload(
    const std::filesystem::path& bundle,
    const std::string& server_url,
    const std::string& token,
    const std::vector<std::string>& more = {},
    std::chrono::milliseconds timeout = std::chrono::seconds(60));

// The whole file's bytes; empty when it cannot be read.
std::string ReadFile(const std::filesystem::path& path);

}  // namespace rfs::testing

#endif  // RFS_TESTS_TESTING_RUN_COMMAND_H_
