#ifndef RFS_SERVER_CLI_SERVICE_H_
#define RFS_SERVER_CLI_SERVICE_H_

#include <string>
#include <string_view>

namespace rfs::cli {

// Makes the default logger the server log in `format`: "text" (stderr, a
// time and level per line), "json" (one JSON object per line on stderr:
// ts, level, msg), "journal" (systemd's journal through sd_journal_send, the
// level as PRIORITY, SYSLOG_IDENTIFIER=rfsurvey) or "auto" (the journal when
// stderr is the journal's stream, as $JOURNAL_STREAM says under systemd;
// text otherwise). `level` is a spdlog level name. Returns the format used.
std::string SetUpServerLog(std::string_view format, std::string_view level);

// Tells systemd the service's state ("READY=1", "RELOADING=1",
// "STOPPING=1", "STATUS=..."; lines may be joined with \n) for Type=notify
// units; does nothing when $NOTIFY_SOCKET is unset.
void NotifyService(const std::string& state);

}  // namespace rfs::cli

#endif  // RFS_SERVER_CLI_SERVICE_H_
