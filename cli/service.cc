#include "cli/service.h"

#include <spdlog/sinks/base_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/sinks/systemd_sink.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>

#include "core/time.h"
#include "server/http/json_text.h"

namespace rfs::cli {
namespace {

// One JSON object per line on stderr: {"ts", "level", "msg"}.
class JsonLineSink final : public spdlog::sinks::base_sink<std::mutex> {
 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                        msg.time.time_since_epoch())
                        .count();
    std::string line =
        "{\"ts\":\"" + Rfc3339(Time::FromNs(ns)) + "\",\"level\":\"";
    const auto level = spdlog::level::to_string_view(msg.level);
    line.append(level.data(), level.size());
    line += "\",\"msg\":";
    server::http::AppendJsonString(
        line, std::string_view(msg.payload.data(), msg.payload.size()));
    line += "}\n";
    std::fwrite(line.data(), 1, line.size(), stderr);
  }
  void flush_() override { std::fflush(stderr); }
};

// systemd sets JOURNAL_STREAM to "DEVICE:INODE" of the stream it connected
// to stderr; a match means stderr goes to the journal (sd_journal_stream_fd
// docs), so native journal entries can replace the plain lines.
bool StderrIsTheJournal() {
  const char* stream = std::getenv("JOURNAL_STREAM");
  if (stream == nullptr) return false;
  struct stat st {};
  if (::fstat(STDERR_FILENO, &st) != 0) return false;
  unsigned long long dev = 0, ino = 0;
  if (std::sscanf(stream, "%llu:%llu", &dev, &ino) != 2) return false;
  return dev == st.st_dev && ino == st.st_ino;
}

}  // namespace

std::string SetUpServerLog(std::string_view format, std::string_view level) {
  std::string chosen(format);
  if (chosen == "auto") chosen = StderrIsTheJournal() ? "journal" : "text";
  spdlog::drop("rfsurvey");
  std::shared_ptr<spdlog::logger> log;
  if (chosen == "journal") {
    log = std::make_shared<spdlog::logger>(
        "rfsurvey",
        std::make_shared<spdlog::sinks::systemd_sink_mt>("rfsurvey"));
  } else if (chosen == "json") {
    log = std::make_shared<spdlog::logger>("rfsurvey",
                                           std::make_shared<JsonLineSink>());
  } else {
    log = spdlog::stderr_color_mt("rfsurvey");
    log->set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");
  }
  log->set_level(spdlog::level::from_str(std::string(level)));
  spdlog::set_default_logger(log);
  return chosen;
}

void NotifyService(const std::string& state) {
  (void)sd_notify(/*unset_environment=*/0, state.c_str());
}

}  // namespace rfs::cli
