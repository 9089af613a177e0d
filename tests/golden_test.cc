// Golden digests: every SLAM variant (and a few option sets) on one fixed
// simulated survey, through the binary as a user runs them. The exported TUM
// files' SHA-256, each run's effective spec and metrics, the survey bundle's
// and the fingerprint map's digests must stay byte-identical across
// refactors. A change that must move one updates tests/golden/ in its own
// commit, saying why; the actual values of a failing run are written beside
// the build (the failure message names the file) to make that a copy.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/testing/test_env.h"
#include "storage/sha256.h"
#include "tests/testing/run_command.h"

namespace rfs {
namespace {

using ::rfs::testing::RfsurveyBinary;
using ::rfs::testing::RunCommand;

constexpr auto kSlow = std::chrono::minutes(5);

// `source` names an earlier case whose run a +qr case starts from.
struct Case {
  const char* name;
  const char* variant;
  const char* options;
  const char* source = nullptr;
};

constexpr Case kCases[] = {
    {"groundtruth", "groundtruth", "{}"},
    {"odometry", "odometry", "{}"},
    {"odometry-commands-drift",
     "odometry",
     R"({"source": "commands", "drift_rad_per_m": 0.01})"},
    {"odometry+bearing", "odometry+bearing", "{}"},
    {"odometry+bearing-coarse",
     "odometry+bearing",
     R"({"tinyslam": {"cell_size_m": 0.1}, "visual": {"max_features": 100}})"},
    {"rgbd", "rgbd", "{}"},
    {"rgbd-orb-plane",
     "rgbd",
     R"({"features": {"type": "orb"}, "icp": {"method": "point-to-plane"}})"},
    {"dpslam", "dpslam", "{}"},
    {"dpslam-odometry-50",
     "dpslam",
     R"({"motion": "odometry", "particles": 50})"},
    {"odometry+qr", "odometry+qr", "{}"},
    {"odometry+bearing+qr", "odometry+bearing+qr", "{}", "odometry+bearing"},
    {"rgbd+qr", "rgbd+qr", "{}", "rgbd"},
    {"dpslam+qr", "dpslam+qr", "{}", "dpslam"},
    // Added after the others, so that their run ids (in the TUM headers)
    // stay.
    {"graph", "graph", "{}"},
    {"graph+qr", "graph+qr", "{}", "graph"},
};
constexpr const char* kMapFrom = "odometry+bearing+qr";

std::string Sha256(const std::filesystem::path& p) {
  auto digest = storage::Sha256OfFile(p);
  EXPECT_TRUE(digest.ok()) << digest.status().ToString();
  return digest.ok() ? *digest : std::string();
}

// Runs the binary with `args`; the test fails (naming the command) unless it
// exits 0. Returns its standard output.
std::string Rfsurvey(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {RfsurveyBinary().string()};
  argv.insert(argv.end(), args.begin(), args.end());
  const auto r = RunCommand(argv, kSlow);
  std::string command;
  for (const auto& a : args) command += " " + a;
  EXPECT_EQ(r.exit_code, 0) << "rfsurvey" << command << "\n" << r.err;
  return r.out;
}

class GoldenTest : public ::testing::Test {
 protected:
  std::string Path(const std::string& name) const {
    return (tmp_.path() / name).string();
  }
  std::string Data() const { return Path("data"); }

  nlohmann::json SimulateAndIngest() {
    const std::vector<std::string> args = {
        "simulate", "--world", "office", "--duration", "120", "--seed", "1"};
    std::vector<std::string> with_output = args;
    with_output.insert(with_output.end(), {"-o", Path("survey.tar")});
    Rfsurvey(with_output);
    Rfsurvey({"ingest", Path("survey.tar"), "--data", Data()});
    return {{"command", args}, {"bundle_sha256", Sha256(Path("survey.tar"))}};
  }

  // Runs one case; returns its run id and what is digested of it.
  std::pair<int64_t, nlohmann::json> RunCase(
      const Case& c, const std::map<std::string, int64_t>& runs) {
    nlohmann::json options = nlohmann::json::parse(c.options);
    if (c.source != nullptr) options["source_run"] = runs.at(c.source);
    const std::string out = Rfsurvey({"run",
                                      "--data",
                                      Data(),
                                      "--survey",
                                      "sim-office-s1",
                                      "--variant",
                                      c.variant,
                                      "--seed",
                                      "1",
                                      "--quiet",
                                      "--options-json",
                                      options.dump()});
    const int64_t run = std::atoll(out.c_str());
    nlohmann::json golden = {{"variant", c.variant}, {"options", options}};
    for (const char* frame : {"map", "building"}) {
      const std::string tum = Path(std::string(c.name) + "." + frame + ".tum");
      const auto r = RunCommand({RfsurveyBinary().string(),
                                 "export",
                                 "trajectory",
                                 std::to_string(run),
                                 "--data",
                                 Data(),
                                 "--frame",
                                 frame,
                                 "-o",
                                 tum},
                                kSlow);
      // Only registered variants have a building frame.
      if (r.exit_code == 0) golden[std::string("tum_") + frame] = Sha256(tum);
    }
    return {run, golden};
  }

  // The runs' stored specs and metrics, by run id.
  std::map<int64_t, nlohmann::json> StoredRuns() {
    std::map<int64_t, nlohmann::json> runs;
    std::istringstream lines(Rfsurvey({"runs", "--data", Data(), "--json"}));
    for (std::string line; std::getline(lines, line);) {
      const auto j = nlohmann::json::parse(line);
      runs[j["run"].get<int64_t>()] = j;
    }
    return runs;
  }

  std::string FingerprintMapDigest(int64_t run) {
    const std::string id = Rfsurvey({"fingerprint",
                                     "build",
                                     "--data",
                                     Data(),
                                     "--run",
                                     std::to_string(run),
                                     "--quiet"});
    Rfsurvey({"fingerprint",
              "export",
              std::to_string(std::atoll(id.c_str())),
              "--data",
              Data(),
              "-o",
              Path("map.json")});
    return Sha256(Path("map.json"));
  }

  rfs::testing::TempDir tmp_;
};

TEST_F(GoldenTest, EveryVariantOnTheOfficeSurveyKeepsItsDigestsAndMetrics) {
  nlohmann::json actual = {{"survey", SimulateAndIngest()}};
  ASSERT_FALSE(HasFailure());
  std::map<std::string, int64_t> run_of;
  for (const Case& c : kCases) {
    auto [run, golden] = RunCase(c, run_of);
    run_of[c.name] = run;
    actual["runs"][c.name] = golden;
  }
  ASSERT_FALSE(HasFailure());
  const auto stored = StoredRuns();
  for (const Case& c : kCases) {
    const auto& r = stored.at(run_of[c.name]);
    actual["runs"][c.name]["spec"] = r["spec"];
    actual["runs"][c.name]["metrics"] = r["metrics"];
  }
  actual["fingerprint_map"] = {
      {"from", kMapFrom}, {"sha256", FingerprintMapDigest(run_of[kMapFrom])}};

  const auto written = testing::BinaryDir() / "tests" / "golden-actual.json";
  std::ofstream(written) << actual.dump(2) << "\n";
  const auto golden_path =
      testing::SourceDir() / "tests" / "golden" / "office-120s-seed1.json";
  std::ifstream in(golden_path);
  ASSERT_TRUE(in) << "no golden file " << golden_path;
  const nlohmann::json golden = nlohmann::json::parse(in);
  ASSERT_TRUE(golden.is_object()) << golden_path;
  const nlohmann::json golden_runs = golden.value("runs", nlohmann::json());
  const std::string hint = "\nthis run's values: " + written.string();
  auto in_golden = [](const nlohmann::json& j, const std::string& key) {
    return j.is_object() ? j.value(key, nlohmann::json()).dump(2) : "null";
  };
  EXPECT_EQ(actual["survey"].dump(2), in_golden(golden, "survey")) << hint;
  for (const Case& c : kCases) {
    EXPECT_EQ(actual["runs"][c.name].dump(2), in_golden(golden_runs, c.name))
        << "case " << c.name << hint;
  }
  EXPECT_EQ(golden_runs.size(), std::size(kCases)) << hint;
  EXPECT_EQ(actual["fingerprint_map"].dump(2),
            in_golden(golden, "fingerprint_map"))
      << hint;
}

}  // namespace
}  // namespace rfs
