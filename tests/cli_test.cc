#include <gtest/gtest.h>

#include "core/testing/test_env.h"
#include "tests/testing/run_command.h"

namespace rfs {
namespace {

using ::rfs::testing::RfsurveyBinary;
using ::rfs::testing::RunCommand;

TEST(CliTest, HelpListsCommands) {
  auto r = RunCommand({RfsurveyBinary().string(), "--help"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("rfsurvey"), std::string::npos);
  EXPECT_NE(r.out.find("qr"), std::string::npos) << r.out;
}

TEST(CliTest, VersionPrintsVersionAndCommit) {
  auto r = RunCommand({RfsurveyBinary().string(), "--version"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("rfsurvey 0.1.0 (commit "), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("commit )"), std::string::npos)
      << "empty commit: " << r.out;
}

TEST(CliTest, UnknownArgumentsPrintUsageAndExit2) {
  auto r = RunCommand({RfsurveyBinary().string(), "--no-such-flag"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("rfsurvey: error:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("Usage"), std::string::npos) << r.err;

  auto sub = RunCommand({RfsurveyBinary().string(), "no-such-command"});
  EXPECT_EQ(sub.exit_code, 2);
  auto extra = RunCommand(
      {RfsurveyBinary().string(), "qr", "parse", "i001 x1 y2 t0", "--bogus"});
  EXPECT_EQ(extra.exit_code, 2);
  EXPECT_NE(extra.err.find("parse"), std::string::npos)
      << "usage of the subcommand: " << extra.err;
}

TEST(CliTest, QrParsePrintsPoseOrOneErrorLine) {
  auto ok = RunCommand(
      {RfsurveyBinary().string(), "qr", "parse", "i001 x4.6 y0.6 t-90"});
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_EQ(ok.out,
            "id=1 x_m=4.600 y_m=0.600 theta_deg=-90.00 canonical='i001 x4.6 "
            "y0.6 t-90'\n");

  auto bad = RunCommand(
      {RfsurveyBinary().string(), "qr", "parse", "i001 x4.6m y0.6 t-90"});
  EXPECT_EQ(bad.exit_code, 3);
  EXPECT_EQ(bad.err,
            "rfsurvey: error: INVALID_ARGUMENT: QR landmark text 'i001 x4.6m "
            "y0.6 t-90': field 2 "
            "'x4.6m': x '4.6m' is not a plain decimal number\n");
}

// rfsurvey calibrate camera on OpenCV's 13 chessboard photos: the sensors
// block with the calibrated camera on stdout, every view in the report, and
// an image of another size rejected by name.
TEST(CliTest, CalibrateCameraPrintsTheSensorsBlock) {
  RFS_REQUIRE_DATASET(dir, "calib-chessboard-opencv");
  std::vector<std::string> argv = {RfsurveyBinary().string(), "calibrate",
                                   "camera"};
  for (const char* name :
       {"left01.jpg", "left02.jpg", "left03.jpg", "left04.jpg", "left05.jpg",
        "left06.jpg", "left07.jpg", "left08.jpg", "left09.jpg", "left11.jpg",
        "left12.jpg", "left13.jpg", "left14.jpg", "left.jpg"})
    argv.push_back((dir / name).string());
  argv.insert(argv.end(), {"--board", "9x6", "--square", "0.025"});
  auto r = RunCommand(argv);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"sensors\": {\n    \"rgbd\": {\n      \"rgb\": {"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("\"fx\": 536.07"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"views_used\": 13"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("left.jpg: rejected: size 612x459"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("left02.jpg: 54 corners"), std::string::npos) << r.err;

  auto bad = RunCommand({RfsurveyBinary().string(), "calibrate", "camera",
                         (dir / "left01.jpg").string(), "--board", "9y6"});
  EXPECT_EQ(bad.exit_code, 3);
  EXPECT_EQ(bad.err,
            "rfsurvey: error: INVALID_ARGUMENT: --board: '9y6' is not "
            "COLSxROWS of inner corners (such as 9x6)\n");
  auto missing = RunCommand({RfsurveyBinary().string(), "calibrate", "camera",
                             (dir / "no-such.jpg").string()});
  EXPECT_EQ(missing.exit_code, 4) << missing.err;
}

}  // namespace
}  // namespace rfs
