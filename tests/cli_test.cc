#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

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

// The variant catalogue with its option tables, as the API lists it.
TEST(CliTest, VariantsListsEveryVariantWithItsInputsAndOptions) {
  auto r = RunCommand({RfsurveyBinary().string(), "variants", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json doc = nlohmann::json::parse(r.out);
  std::map<std::string, nlohmann::json> by_name;
  for (const nlohmann::json& v : doc["variants"]) by_name[v["name"]] = v;
  EXPECT_EQ(by_name.size(), 11u);
  ASSERT_TRUE(by_name.contains("dpslam+qr"));
  const nlohmann::json& qr = by_name["dpslam+qr"];
  EXPECT_NE(qr["inputs"].dump().find("landmarks"), std::string::npos);
  EXPECT_NE(qr["inputs"].dump().find("scans"), std::string::npos);
  bool unit = false, input_default = false;
  for (const nlohmann::json& o : qr["options"]) {
    if (o["name"] == "qr.keyframe_angle_deg") unit = o["unit"] == "deg";
    if (o["name"] == "min_travel_m") input_default = o["default"] == -1.0;
  }
  EXPECT_TRUE(unit) << qr.dump();
  EXPECT_TRUE(input_default) << qr.dump();
  auto text = RunCommand({RfsurveyBinary().string(), "variants"});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("drift_rad_per_m"), std::string::npos) << text.out;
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
  std::vector<std::string> argv = {
      RfsurveyBinary().string(), "calibrate", "camera"};
  for (const char* name : {"left01.jpg",
                           "left02.jpg",
                           "left03.jpg",
                           "left04.jpg",
                           "left05.jpg",
                           "left06.jpg",
                           "left07.jpg",
                           "left08.jpg",
                           "left09.jpg",
                           "left11.jpg",
                           "left12.jpg",
                           "left13.jpg",
                           "left14.jpg",
                           "left.jpg"})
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

  auto bad = RunCommand({RfsurveyBinary().string(),
                         "calibrate",
                         "camera",
                         (dir / "left01.jpg").string(),
                         "--board",
                         "9y6"});
  EXPECT_EQ(bad.exit_code, 3);
  EXPECT_EQ(bad.err,
            "rfsurvey: error: INVALID_ARGUMENT: --board: '9y6' is not "
            "COLSxROWS of inner corners (such as 9x6)\n");
  auto missing = RunCommand({RfsurveyBinary().string(),
                             "calibrate",
                             "camera",
                             (dir / "no-such.jpg").string()});
  EXPECT_EQ(missing.exit_code, 4) << missing.err;
}

TEST(CliTest, QrDecodePrintsTextAndCornersOrADash) {
  RFS_REQUIRE_DATASET(photos, "qrcode-photos");
  const std::string with_code = (photos / "qrcode-1" / "1.png").string();
  const std::string without = (photos / "qrcode-3" / "23.png").string();
  auto r = RunCommand(
      {RfsurveyBinary().string(), "qr", "decode", with_code, without});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  // Text, the four corners (pixels) and the quality, one line per code.
  EXPECT_EQ(r.out,
            with_code +
                " 'MEBKM:URL:http\\://en.wikipedia.org/wiki/Main_Page;;' "
                "177.5,137.0 447.5,141.5 468.0,398.5 154.0,398.0 quality "
                "1.00\n" +
                without + " -\n");
  // Not a landmark text: a warning, not an error.
  EXPECT_NE(r.err.find("rfsurvey: warning: " + with_code + ": not a landmark"),
            std::string::npos)
      << r.err;
  auto missing = RunCommand(
      {RfsurveyBinary().string(), "qr", "decode", "/no/such/image.png"});
  EXPECT_EQ(missing.exit_code, 4);
  EXPECT_EQ(missing.err,
            "rfsurvey: error: NOT_FOUND: /no/such/image.png: no such file\n");
}

TEST(CliTest, GraphOptimizeWritesG2oAndToro) {
  ::rfs::testing::TempDir dir;
  const std::string in = (dir.path() / "square.g2o").string();
  {
    // A square with noisy odometry and one loop closure.
    std::ofstream f(in);
    f << "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1.1 0 1.6\n"
         "VERTEX_SE2 2 1.2 1.1 3.1\nVERTEX_SE2 3 0.1 1.2 -1.5\n";
    const char* info = " 100 0 0 100 0 1000\n";
    f << "EDGE_SE2 0 1 1 0 1.5708" << info << "EDGE_SE2 1 2 1 0 1.5708" << info
      << "EDGE_SE2 2 3 1 0 1.5708" << info << "EDGE_SE2 3 0 1 0 1.5708" << info;
  }
  const std::string out = (dir.path() / "out.g2o").string();
  auto r = RunCommand(
      {RfsurveyBinary().string(), "graph", "optimize", in, "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("ceres/chi2 from chordal: 4 nodes, 4 edges, 0 priors"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("(CONVERGENCE)"), std::string::npos) << r.out;
  std::ifstream written(out);
  std::stringstream text;
  text << written.rdbuf();
  EXPECT_EQ(text.str().rfind("VERTEX_SE2 0 0 0 0\n", 0), 0u) << text.str();
  EXPECT_NE(text.str().find("EDGE_SE2 3 0 1 0 1.5708 100 0 0 100 0 1000\n"),
            std::string::npos);
  auto cost = RunCommand({RfsurveyBinary().string(), "graph", "cost", out});
  EXPECT_EQ(cost.exit_code, 0) << cost.err;
  EXPECT_NE(cost.out.find("chi2 "), std::string::npos);

  const std::string toro = (dir.path() / "out.graph").string();
  auto t = RunCommand({RfsurveyBinary().string(),
                       "graph",
                       "optimize",
                       in,
                       "-o",
                       toro,
                       "--optimizer",
                       "sgd",
                       "--objective",
                       "sesync"});
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_NE(t.out.find("sgd/sesync"), std::string::npos) << t.out;
  std::ifstream toro_file(toro);
  std::string first;
  std::getline(toro_file, first);
  EXPECT_EQ(first, "VERTEX2 0 0 0 0");

  auto bad = RunCommand({RfsurveyBinary().string(),
                         "graph",
                         "optimize",
                         in,
                         "-o",
                         out,
                         "--objective",
                         "l1"});
  EXPECT_EQ(bad.exit_code, 3);
  EXPECT_NE(bad.err.find("--objective: unknown objective 'l1'"),
            std::string::npos)
      << bad.err;
  {
    std::ofstream f(dir.path() / "broken.g2o");
    f << "VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 1 1 0\n";
  }
  auto broken = RunCommand({RfsurveyBinary().string(),
                            "graph",
                            "optimize",
                            (dir.path() / "broken.g2o").string(),
                            "-o",
                            out});
  EXPECT_EQ(broken.exit_code, 3);
  EXPECT_NE(broken.err.find("broken.g2o:2: EDGE_SE2 needs 11 fields, found 4"),
            std::string::npos)
      << broken.err;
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
  // One row per method: mean, median, p75, p90, exact-point rate, building,
  // floor.
  EXPECT_NE(eval.out.find("queries trn11-m01,trn12-m01,trn13-m01,trn14-m01,"
                          "trn15-m01: 480 windows"),
            std::string::npos)
      << eval.out;
  EXPECT_NE(eval.out.find("kl           0.252     0.010     0.100     0.659 "
                          "  0.938    1.000  1.000        0"),
            std::string::npos)
      << eval.out;
  for (const char* m : {"\nknn ", "\nwknn ", "\nhorus ", "\nsorensen "})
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
  EXPECT_NE(eval.out.find("kl           0.001     0.001     0.002     0.002 "
                          "  1.000    1.000  1.000        0"),
            std::string::npos)
      << eval.out;
  EXPECT_NE(eval.out.find("horus        0.000     0.000     0.000     0.000 "
                          "  1.000    1.000  1.000        0"),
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
