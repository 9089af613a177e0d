// rfsurvey backup / restore: a consistent online backup of an embedded data
// directory, and putting one back.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "cli/app.h"
#include "cli/commands.h"
#include "server/backup/backup.h"

namespace rfs::cli {

void RegisterBackupCommands(CommandRegistry& registry) {
  struct Args {
    std::filesystem::path data_dir;
    std::filesystem::path file;
  };
  auto a = std::make_shared<Args>();
  CLI::App* backup = registry.Add(
      nullptr,
      "backup",
      "Back a data directory up into one tar file while the server runs: the "
      "database through SQLite's online backup (one snapshot), the frame "
      "objects it refers to, uploads in progress",
      [a]() -> int {
        auto s = server::backup::Backup(a->data_dir, a->file);
        if (!s.ok()) return ReportError(s.status());
        std::printf(
            "backed up %s to %s: schema version %d, database %.1f MB, %lld "
            "frame objects (%.1f MB), %lld uploads in progress\n",
            a->data_dir.string().c_str(),
            a->file.string().c_str(),
            s->schema_version,
            static_cast<double>(s->database_bytes) / 1e6,
            static_cast<long long>(s->frames),
            static_cast<double>(s->frame_bytes) / 1e6,
            static_cast<long long>(s->uploads));
        if (s->uploads_missing > 0) {
          std::fprintf(stderr,
                       "rfsurvey: %lld upload(s) finished while the backup "
                       "ran; a restore has their rows but not their bytes, "
                       "and their clients must send them again\n",
                       static_cast<long long>(s->uploads_missing));
        }
        return kExitOk;
      });
  backup->add_option("--data", a->data_dir, "The data directory")->required();
  backup->add_option("-o,--output", a->file, "The backup file to write (.tar)")
      ->required();

  CLI::App* restore = registry.Add(
      nullptr,
      "restore",
      "Restore a backup into a new (or empty) data directory; a backup of "
      "an older rfsurvey is migrated, one of a newer rfsurvey is refused",
      [a]() -> int {
        auto s = server::backup::Restore(a->file, a->data_dir);
        if (!s.ok()) return ReportError(s.status());
        std::printf(
            "restored %s into %s: %lld frame objects, %lld uploads in "
            "progress, schema version %d%s (backed up by rfsurvey %s)\n",
            a->file.string().c_str(),
            a->data_dir.string().c_str(),
            static_cast<long long>(s->frames),
            static_cast<long long>(s->uploads),
            s->schema_version,
            s->backup_schema_version == s->schema_version
                ? ""
                : (" (migrated from " +
                   std::to_string(s->backup_schema_version) + ")")
                      .c_str(),
            s->rfsurvey_version.c_str());
        return kExitOk;
      });
  restore->add_option("file", a->file, "The backup file")
      ->required()
      ->check(CLI::ExistingFile);
  restore
      ->add_option("--data",
                   a->data_dir,
                   "The data directory to create (must not exist, or be "
                   "empty)")
      ->required();
}

}  // namespace rfs::cli
