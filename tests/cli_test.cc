#include <gtest/gtest.h>

#include <fstream>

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

TEST(CliTest, ImportUjiLibAndEvaluateLocalisation) {
  RFS_REQUIRE_DATASET(uji, "wifi-uji-lib");
  rfs::testing::TempDir tmp;
  const std::string out = (tmp.path() / "uji").string();
  auto imported = RunCommand({RfsurveyBinary().string(),
                              "import",
                              "uji-lib",
                              uji.string(),
                              "-o",
                              out});
  ASSERT_EQ(imported.exit_code, 0) << imported.err;
  EXPECT_NE(imported.out.find("15 sets, 8640 scans in 1440 windows"),
            std::string::npos)
      << imported.out;
  EXPECT_NE(imported.out.find("floor 0 -> (12.914, 29.217) floor 3"),
            std::string::npos);

  const std::string plot = (tmp.path() / "cdf.png").string();
  auto eval = RunCommand({RfsurveyBinary().string(),
                          "eval",
                          "locate",
                          "--dataset",
                          out,
                          "--train",
                          "trn0*,trn10*",
                          "--queries",
                          "trn1[1-5]*",
                          "--plot",
                          plot});
  ASSERT_EQ(eval.exit_code, 0) << eval.err;
  // One row per method: mean, median, p75, p90, exact-point rate, floor.
  EXPECT_NE(eval.out.find("queries trn11-m01,trn12-m01,trn13-m01,trn14-m01,"
                          "trn15-m01: 480 windows"),
            std::string::npos)
      << eval.out;
  EXPECT_NE(eval.out.find("kl           0.252     0.010     0.092     0.658 "
                          "  0.938  1.000        0"),
            std::string::npos)
      << eval.out;
  for (const char* m : {"\nknn ", "\nwknn ", "\nhorus "})
    EXPECT_NE(eval.out.find(m), std::string::npos) << m;
  std::ifstream png(plot, std::ios::binary);
  std::string magic(8, '\0');
  png.read(magic.data(), 8);
  EXPECT_EQ(magic, std::string("\x89PNG\r\n\x1a\n", 8));

  auto none = RunCommand({RfsurveyBinary().string(),
                          "eval",
                          "locate",
                          "--dataset",
                          out});  // Default --queries 'tst*'.
  EXPECT_EQ(none.exit_code, 3);
  EXPECT_NE(none.err.find("--queries: 'tst*' matches no set"),
            std::string::npos)
      << none.err;
}

TEST(CliTest, ImportUjiIndoorLocAndEvaluate) {
  rfs::testing::TempDir tmp;
  const std::string header =
      "WAP001,WAP002,WAP003,LONGITUDE,LATITUDE,FLOOR,BUILDINGID,SPACEID,"
      "RELATIVEPOSITION,USERID,PHONEID,TIMESTAMP\n";
  auto write = [&](const char* name, const std::string& rows) {
    std::ofstream f(tmp.path() / name);
    f << header << rows;
  };
  std::string train;
  for (int i = 0; i < 4; ++i) {
    train += "-40,-70,100,0,0,1,0,1,1,1,1," + std::to_string(1000 + i) + "\n";
    train += "-70,-45,-80,10,0,1,0,2,1,1,1," + std::to_string(2000 + i) + "\n";
    train += "100,-75,-42,20,0,2,0,3,1,1,1," + std::to_string(3000 + i) + "\n";
  }
  write("trainingData.csv", train);
  write(
      "validationData.csv",
      "-42,-72,100,0,0,1,0,0,0,0,0,5000\n100,-73,-44,20,0,2,0,0,0,0,0,5001\n");
  const std::string out = (tmp.path() / "ds").string();
  auto imported = RunCommand({RfsurveyBinary().string(),
                              "import",
                              "ujiindoorloc",
                              tmp.path().string(),
                              "-o",
                              out});
  ASSERT_EQ(imported.exit_code, 0) << imported.err;
  EXPECT_NE(imported.out.find("trn (12 scans, 12 windows, 3 points)"),
            std::string::npos)
      << imported.out;
  auto eval = RunCommand({RfsurveyBinary().string(),
                          "eval",
                          "locate",
                          "--dataset",
                          out,
                          "--train",
                          "trn",
                          "--queries",
                          "tst"});
  ASSERT_EQ(eval.exit_code, 0) << eval.err;
  // Both validation scans are found at their reference points (floors
  // included); kNN's three neighbours are the whole map.
  EXPECT_NE(eval.out.find("kl           0.001     0.001     0.001     0.002 "
                          "  1.000  1.000        0"),
            std::string::npos)
      << eval.out;
  EXPECT_NE(eval.out.find("horus        0.000     0.000     0.000     0.000 "
                          "  1.000  1.000        0"),
            std::string::npos)
      << eval.out;
  auto missing = RunCommand({RfsurveyBinary().string(),
                             "eval",
                             "locate",
                             "--dataset",
                             out + "-none"});
  EXPECT_EQ(missing.exit_code, 4) << missing.err;
  auto bad = RunCommand({RfsurveyBinary().string(),
                         "eval",
                         "locate",
                         "--dataset",
                         out,
                         "--train",
                         "trn",
                         "--queries",
                         "tst",
                         "--methods",
                         "kl,svm"});
  EXPECT_EQ(bad.exit_code, 3);
  EXPECT_NE(bad.err.find("--methods"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace rfs
