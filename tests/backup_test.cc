// rfsurvey backup / restore through the binary: backups taken while an
// ingest writes restore to a consistent data directory; a damaged backup
// restores nothing; a newer binary upgrades an older data directory (and
// backup) in place while an older one refuses a newer data directory or
// backup with a message naming both versions.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <fstream>
#include <thread>

#include "storage/data_dir.h"
#include "storage/database.h"
#include "storage/schema.h"
#include "tests/testing/run_command.h"
#include "tests/testing/server_fixture.h"

namespace rfs {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::RunCommand;

testing::CommandResult Rfsurvey(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {testing::RfsurveyBinary().string()};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunCommand(argv, std::chrono::seconds(120));
}

storage::OpenOptions AsFound() {
  storage::OpenOptions o;
  o.create_if_missing = false;
  o.migrate = false;
  return o;
}

int64_t SchemaOf(const fs::path& data) {
  auto db = storage::Database::Open(data / "rfsurvey.db", AsFound());
  EXPECT_TRUE(db.ok()) << db.status();
  return db.ok() ? *db->QueryInt64("PRAGMA user_version") : -1;
}

TEST(BackupTest, TakenWhileAnIngestRunsRestoresConsistently) {
  testing::TempDir tmp;
  const fs::path data = tmp.path() / "data";
  const fs::path a = testing::MakeBundle(tmp.path(), "survey-a", 3, 1);
  const fs::path b = testing::MakeBundle(tmp.path(), "survey-b", 60, 2);
  auto r = Rfsurvey({"ingest", a.string(), "--data", data.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto survey_a = testing::LoadSurvey(data, SurveyId("survey-a"));
  ASSERT_TRUE(survey_a.ok());

  // Backups one after the other while survey-b ingests in another process;
  // those started before the ingest ended count as taken during it.
  std::atomic<bool> ingesting = true;
  testing::CommandResult ingest;
  std::thread writer([&] {
    ingest = Rfsurvey({"ingest", b.string(), "--data", data.string()});
    ingesting = false;
  });
  std::vector<fs::path> during;
  while (ingesting && during.size() < 20) {
    const fs::path out =
        tmp.path() / ("during-" + std::to_string(during.size()) + ".tar");
    const bool started_during = ingesting;
    r = Rfsurvey({"backup", "--data", data.string(), "-o", out.string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    if (started_during) during.push_back(out);
  }
  writer.join();
  ASSERT_EQ(ingest.exit_code, 0) << ingest.err;
  ASSERT_FALSE(during.empty()) << "the ingest ended before a backup did";
  auto survey_b = testing::LoadSurvey(data, SurveyId("survey-b"));
  ASSERT_TRUE(survey_b.ok());
  const fs::path after = tmp.path() / "after.tar";
  r = Rfsurvey({"backup", "--data", data.string(), "-o", after.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("backed up"));
  during.push_back(after);

  // Each restores (the restore checks the database's integrity and that
  // every frame object it names is there and hashes to its name) with
  // survey-a whole and survey-b whole or absent: never half of it.
  int with_b = 0;
  for (size_t i = 0; i < during.size(); ++i) {
    const fs::path restored = tmp.path() / ("restored-" + std::to_string(i));
    r = Rfsurvey({"restore", during[i].string(), "--data", restored.string()});
    ASSERT_EQ(r.exit_code, 0) << during[i] << ": " << r.err;
    EXPECT_EQ(*testing::LoadSurvey(restored, SurveyId("survey-a")), *survey_a);
    auto restored_b = testing::LoadSurvey(restored, SurveyId("survey-b"));
    const int64_t surveys = testing::SurveyCount(restored);
    if (restored_b.ok()) {
      EXPECT_EQ(*restored_b, *survey_b) << during[i];
      EXPECT_EQ(surveys, 2);
      ++with_b;
    } else {
      EXPECT_EQ(surveys, 1) << during[i];
    }
  }
  EXPECT_GE(with_b, 1);  // The one taken after the ingest, at least.
  std::printf("backups during the ingest: %zu, of which with survey-b: %d\n",
              during.size() - 1,
              with_b - 1);

  // A restored directory serves: the CLI reads it.
  r = Rfsurvey({"surveys", "--data", (tmp.path() / "restored-0").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("survey-a"));
  // Never over a directory in use.
  r = Rfsurvey({"restore", after.string(), "--data", data.string()});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("not empty"));
  r = Rfsurvey({"backup", "--data", data.string(), "-o", after.string()});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_THAT(r.err, HasSubstr("exists"));
}

TEST(BackupTest, DamagedBackupRestoresNothing) {
  testing::TempDir tmp;
  const fs::path data = tmp.path() / "data";
  const fs::path bundle = testing::MakeBundle(tmp.path(), "survey-a", 2, 3);
  ASSERT_EQ(
      Rfsurvey({"ingest", bundle.string(), "--data", data.string()}).exit_code,
      0);
  const fs::path good = tmp.path() / "good.tar";
  ASSERT_EQ(Rfsurvey({"backup", "--data", data.string(), "-o", good.string()})
                .exit_code,
            0);
  std::string bytes = testing::ReadFile(good);
  // One byte of the last frame object flipped: its hash no longer matches.
  const size_t end = bytes.find_last_not_of('\0');
  ASSERT_NE(end, std::string::npos);
  std::string flipped = bytes;
  flipped[end] = static_cast<char>(flipped[end] ^ 0x5a);
  std::ofstream(tmp.path() / "flipped.tar", std::ios::binary) << flipped;
  std::ofstream(tmp.path() / "short.tar", std::ios::binary)
      << bytes.substr(0, bytes.size() / 2);
  std::ofstream(tmp.path() / "other.tar", std::ios::binary)
      << testing::ReadFile(bundle);
  for (const auto& [file, what] :
       std::vector<std::pair<std::string, std::string>>{
           {"flipped.tar", "does not match its name"},
           {"short.tar", "truncated"},
           {"other.tar", "not an rfsurvey backup"}}) {
    const fs::path target = tmp.path() / ("from-" + file);
    auto r = Rfsurvey(
        {"restore", (tmp.path() / file).string(), "--data", target.string()});
    EXPECT_EQ(r.exit_code, 3) << file << ": " << r.err;
    EXPECT_THAT(r.err, HasSubstr(what)) << file;
    EXPECT_FALSE(fs::exists(target)) << file;
  }
  // Nothing was left beside the targets either.
  for (const auto& entry : fs::directory_iterator(tmp.path())) {
    EXPECT_EQ(entry.path().filename().string().find(".restoring"),
              std::string::npos)
        << entry.path();
  }
}

// What a data directory of schema version `version` (< latest) holds: the
// steps after it undone. (Version 4 only added fingerprint_maps.)
void Downgrade(const fs::path& data, int version) {
  ASSERT_EQ(version, storage::LatestSchemaVersion() - 1);
  auto db = storage::Database::Open(data / "rfsurvey.db", AsFound());
  ASSERT_TRUE(db.ok());
  ASSERT_TRUE(db->Exec("DROP TABLE fingerprint_maps; PRAGMA user_version = " +
                       std::to_string(version))
                  .ok());
}

TEST(BackupTest, NewerBinaryUpgradesOlderDataOlderBinaryRefusesNewer) {
  testing::TempDir tmp;
  const fs::path data = tmp.path() / "data";
  const fs::path bundle = testing::MakeBundle(tmp.path(), "survey-a", 1, 4);
  ASSERT_EQ(
      Rfsurvey({"ingest", bundle.string(), "--data", data.string()}).exit_code,
      0);
  const int latest = storage::LatestSchemaVersion();
  Downgrade(data, latest - 1);

  // A backup of the older directory leaves it as it was (backups never
  // migrate), and restores migrated.
  const fs::path old_backup = tmp.path() / "old.tar";
  auto r =
      Rfsurvey({"backup", "--data", data.string(), "-o", old_backup.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("schema version " + std::to_string(latest - 1)));
  EXPECT_EQ(SchemaOf(data), latest - 1);
  r = Rfsurvey({"restore",
                old_backup.string(),
                "--data",
                (tmp.path() / "restored").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out,
              HasSubstr("schema version " + std::to_string(latest) +
                        " (migrated from " + std::to_string(latest - 1) + ")"));

  // This binary opens the older directory in place: migrated, data kept,
  // the new table usable.
  r = Rfsurvey({"surveys", "--data", data.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("survey-a"));
  EXPECT_EQ(SchemaOf(data), latest);
  r = Rfsurvey({"fingerprint", "list", "--data", data.string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;

  // A directory a newer rfsurvey wrote: refused by serve and every command,
  // untouched; its backup is refused by restore.
  {
    auto db = storage::Database::Open(data / "rfsurvey.db", AsFound());
    ASSERT_TRUE(db.ok());
    ASSERT_TRUE(db->Exec("CREATE TABLE from_the_future (key INTEGER PRIMARY "
                         "KEY) STRICT; PRAGMA user_version = " +
                         std::to_string(latest + 1))
                    .ok());
  }
  const std::string newer = "database schema version " +
                            std::to_string(latest + 1) +
                            " is newer than this build of rfsurvey knows (" +
                            std::to_string(latest) + ")";
  r = Rfsurvey({"serve", "--data", data.string(), "--listen", "127.0.0.1:0"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(newer));
  EXPECT_THAT(r.err, HasSubstr("upgrade rfsurvey"));
  r = Rfsurvey({"surveys", "--data", data.string()});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr(newer));
  EXPECT_EQ(SchemaOf(data), latest + 1);
  const fs::path new_backup = tmp.path() / "new.tar";
  r = Rfsurvey({"backup", "--data", data.string(), "-o", new_backup.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = Rfsurvey({"restore",
                new_backup.string(),
                "--data",
                (tmp.path() / "from-new").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err,
              HasSubstr("schema version " + std::to_string(latest + 1) +
                        ", written by rfsurvey "));
  EXPECT_THAT(r.err,
              HasSubstr("knows schema versions up to " +
                        std::to_string(latest) + ": restore it with rfsurvey"));
  EXPECT_FALSE(fs::exists(tmp.path() / "from-new"));
}

}  // namespace
}  // namespace rfs
