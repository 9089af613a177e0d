// rfsurvey run / runs / export / eval on a stored run, through the binary:
// the local run uses the server's job code, is deterministic, and refuses to
// run beside a server.
#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <map>
#include <sstream>

#include "core/testing/test_env.h"
#include "ingest/testing/synthetic_bundle.h"
#include "tests/testing/run_command.h"

namespace rfs {
namespace {

using ::rfs::testing::ReadFile;
using ::rfs::testing::RfsurveyBinary;
using ::rfs::testing::RunCommand;
using ::rfs::testing::RunVariant;
using ::testing::HasSubstr;

class RunCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ingest::testing::SyntheticOptions o;
    o.rgb_bytes = 1000;
    o.depth_bytes = 2000;
    o.frames = 4;
    o.duration_s = 6;
    o.survey_id = "cli-runs";
    survey_ = ingest::testing::MakeSyntheticSurvey(o);
    const auto bundle = tmp_.path() / "b.tar";
    ASSERT_TRUE(ingest::testing::WriteSyntheticBundle(survey_, bundle).ok());
    auto r = RunCommand({Bin(), "ingest", bundle.string(), "--data", Data()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static std::string Bin() { return RfsurveyBinary().string(); }
  std::string Data() const { return (tmp_.path() / "data").string(); }
  std::string Out(const std::string& name) const {
    return (tmp_.path() / name).string();
  }

  rfs::testing::TempDir tmp_;
  ingest::testing::SyntheticSurvey survey_;
};

TEST_F(RunCliTest, RunsAreDeterministicListedExportedAndEvaluated) {
  const auto run = [&] {
    return RunVariant(
        Data(),
        "cli-runs",
        "odometry",
        {"--seed", "7", "--options-json", R"({"drift_rad_per_m": 0.01})"});
  };
  auto first = run();
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_EQ(first.out, "1\n");
  EXPECT_THAT(first.err, HasSubstr("dead reckoning"));
  EXPECT_THAT(first.err, HasSubstr("ate_map (se2): rmse"));
  auto second = run();
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_EQ(second.out, "2\n");

  for (const char* id : {"1", "2"}) {
    auto e = RunCommand({Bin(),
                         "export",
                         "trajectory",
                         id,
                         "--data",
                         Data(),
                         "--format",
                         "csv",
                         "-o",
                         Out(std::string(id) + ".csv")});
    ASSERT_EQ(e.exit_code, 0) << e.err;
  }
  const std::string a = ReadFile(Out("1.csv"));
  std::string b = ReadFile(Out("2.csv"));
  EXPECT_THAT(a, HasSubstr("# frame: map"));
  // Same inputs, options and seed: the same trajectory (only the run id in
  // the header differs).
  const auto body = [](const std::string& s) {
    return s.substr(s.find("t_ns,"));
  };
  EXPECT_EQ(body(a), body(b));
  EXPECT_EQ(std::count(a.begin(), a.end(), '\n'),
            static_cast<long>(survey_.odometry.size()) + 3)
      << "one pose per encoder sample (commands change at sample times)";

  auto list = RunCommand({Bin(), "runs", "--data", Data()});
  ASSERT_EQ(list.exit_code, 0) << list.err;
  EXPECT_THAT(list.out, HasSubstr("odometry"));
  EXPECT_THAT(list.out, HasSubstr("done"));

  auto gt = RunCommand({Bin(),
                        "export",
                        "groundtruth",
                        "cli-runs",
                        "--data",
                        Data(),
                        "-o",
                        Out("gt.txt")});
  ASSERT_EQ(gt.exit_code, 0) << gt.err;
  auto tum = RunCommand({Bin(),
                         "export",
                         "trajectory",
                         "1",
                         "--data",
                         Data(),
                         "-o",
                         Out("1.txt")});
  ASSERT_EQ(tum.exit_code, 0) << tum.err;
  // The stored run evaluated directly and through its exported files agree.
  auto stored = RunCommand(
      {Bin(), "eval", "ate", "--run", "1", "--data", Data(), "--align", "se2"});
  auto files = RunCommand({Bin(),
                           "eval",
                           "ate",
                           "--est",
                           Out("1.txt"),
                           "--gt",
                           Out("gt.txt"),
                           "--align",
                           "se2"});
  ASSERT_EQ(stored.exit_code, 0) << stored.err;
  ASSERT_EQ(files.exit_code, 0) << files.err;
  EXPECT_THAT(stored.out, HasSubstr("absolute_translational_error.rmse"));
  // The files carry 6 decimals (micrometres): equal to that precision.
  const auto values = [](const std::string& out) {
    std::map<std::string, double> v;
    std::istringstream in(out);
    std::string name, unit;
    double x;
    while (in >> name) {
      if (name == "alignment") {
        in >> unit;
        continue;
      }
      in >> x >> unit;
      v[name] = x;
    }
    return v;
  };
  const auto sv = values(stored.out);
  const auto fv = values(files.out);
  ASSERT_EQ(sv.size(), 7u) << stored.out;
  ASSERT_EQ(fv.size(), sv.size()) << files.out;
  for (const auto& [name, x] : sv) EXPECT_NEAR(x, fv.at(name), 2e-6) << name;
  auto rpe = RunCommand({Bin(),
                         "eval",
                         "rpe",
                         "--run",
                         "2",
                         "--data",
                         Data(),
                         "--delta",
                         "1",
                         "--delta-unit",
                         "s"});
  EXPECT_EQ(rpe.exit_code, 0) << rpe.err;
  EXPECT_THAT(rpe.out, HasSubstr("translational_error.rmse"));
}

TEST_F(RunCliTest, BadRequestsGetTheirExitCodes) {
  auto variant = RunVariant(Data(), "cli-runs", "nope");
  EXPECT_EQ(variant.exit_code, 3);
  EXPECT_THAT(variant.err, HasSubstr("--variant: no variant 'nope'"));
  auto survey = RunVariant(Data(), "missing", "odometry");
  EXPECT_EQ(survey.exit_code, 4);
  EXPECT_THAT(survey.err, HasSubstr("no survey 'missing'"));
  auto option = RunVariant(Data(),
                           "cli-runs",
                           "odometry",
                           {"--options-json", R"({"turn_speed": 1})"});
  EXPECT_EQ(option.exit_code, 3);
  EXPECT_THAT(option.err, HasSubstr("options: turn_speed: unknown option"));
  auto range = RunVariant(Data(),
                          "cli-runs",
                          "odometry",
                          {"--options-json", R"({"drift_rad_per_m": "x"})"});
  EXPECT_EQ(range.exit_code, 3);
  EXPECT_THAT(range.err, HasSubstr("drift_rad_per_m: must be a number"));
  auto no_run = RunCommand(
      {Bin(), "export", "trajectory", "9", "--data", Data(), "-o", "-"});
  EXPECT_EQ(no_run.exit_code, 4);
  auto no_data = RunCommand({Bin(), "runs", "--data", Out("nowhere")});
  EXPECT_EQ(no_data.exit_code, 4);
  auto both = RunCommand({Bin(), "eval", "ate", "--run", "1", "--est", "x"});
  EXPECT_EQ(both.exit_code, 3);

  // A server holds the data directory: the local run is refused and nothing
  // is queued.
  const auto lock_path = std::filesystem::path(Data()) / "serve.lock";
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  auto locked = RunVariant(Data(), "cli-runs", "odometry");
  ::close(fd);
  EXPECT_NE(locked.exit_code, 0);
  EXPECT_THAT(locked.err, HasSubstr("a server is using"));
  auto list = RunCommand({Bin(), "runs", "--data", Data()});
  EXPECT_THAT(list.out, ::testing::Not(HasSubstr("odometry")));
}

}  // namespace
}  // namespace rfs
