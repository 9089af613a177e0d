#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fingerprint/device_calibration.h"
#include "fingerprint/evaluation.h"
#include "fingerprint/localizer.h"
#include "fingerprint/tracker.h"

namespace rfs::fingerprint {
namespace {

// The names of a schema's options, in order.
std::vector<std::string> Names(const OptionList& list) {
  std::vector<std::string> out;
  for (const OptionInfo& o : list.info()) out.push_back(o.name);
  return out;
}

bool Offers(const OptionList& list, const std::string& name) {
  const std::vector<std::string> names = Names(list);
  return std::find(names.begin(), names.end(), name) != names.end();
}

TEST(LocalizerOptionsSchemaTest, DefaultsLieWithinTheirRangesAndReadBack) {
  EXPECT_TRUE(LocalizerOptions().Validate().ok());
  EXPECT_TRUE(CalibrationOptions().Validate().ok());
  EXPECT_TRUE(TrackerOptions().Validate().ok());
  EXPECT_TRUE(EvaluationOptions().Validate().ok());
  // Every sub-struct's options under its member's name, the smoothing
  // nested twice; the optional fields stay out.
  const auto& schema = LocalizerOptions::Schema();
  EXPECT_EQ(schema.size(), 37u);
  for (const char* name : {"kl.smoothing.kde_bandwidth_db",
                           "kl.divergence",
                           "kl.kernel_sigma",
                           "knn.k",
                           "horus.model",
                           "sorensen.exponent",
                           "offset.gain_step",
                           "levels.selection",
                           "top_matches"}) {
    EXPECT_TRUE(Offers(schema, name)) << name;
  }
  EXPECT_FALSE(Offers(schema, "sorensen.min_rssi_dbm"));
  EXPECT_FALSE(Offers(schema, "kl.single_scan_smoothing.heard_prior"));
  // What is written reads back to the same values.
  const nlohmann::json written = schema.Write(schema.Defaults());
  EXPECT_EQ(written["kl"]["divergence"], "symmetric");
  EXPECT_EQ(written["levels"]["selection"], "hierarchical");
  EXPECT_EQ(written["kl"]["smoothing"]["floor_fraction"], 0.01);
  auto read = schema.Read(written);
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(schema.ValuesOf(*read), schema.Defaults());
}

TEST(LocalizerOptionsSchemaTest, ReadsNestedOptionsAndRefusesUnknownOnes) {
  const auto& schema = LocalizerOptions::Schema();
  auto o = schema.Read(nlohmann::json::parse(
      R"({"kl": {"kernel_sigma": 5, "one_sided": "presence-only",
                 "smoothing": {"heard_prior": 2}},
          "horus": {"model": "not-heard-as-value"},
          "levels": {"selection": "flat", "vote_scans": false}})"));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->kl.kernel_sigma, 5);
  EXPECT_EQ(o->kl.one_sided, OneSidedAps::kPresenceOnly);
  EXPECT_EQ(o->kl.smoothing.heard_prior, 2);
  EXPECT_EQ(o->horus.model, HorusModel::kNotHeardAsValue);
  EXPECT_EQ(o->levels.selection, LevelSelection::kFlat);
  EXPECT_FALSE(o->levels.vote_scans);
  EXPECT_EQ(o->knn.k, KnnOptions().k);
  // The struct's own defaults outside the schema are kept.
  EXPECT_TRUE(o->kl.single_scan_smoothing.has_value());

  const Status unknown =
      schema.Read(nlohmann::json::parse(R"({"kl": {"sigma": 5}})")).status();
  EXPECT_EQ(unknown.context(), "kl.sigma");
  EXPECT_NE(unknown.message().find("kl.kernel_sigma"), std::string::npos)
      << unknown;
  const Status choice =
      schema.Read(nlohmann::json::parse(R"({"kl": {"divergence": "js"}})"))
          .status();
  EXPECT_EQ(choice.context(), "kl.divergence");
  EXPECT_NE(choice.message().find("symmetric, query-to-site, site-to-query"),
            std::string::npos)
      << choice;
}

TEST(LocalizerOptionsSchemaTest, ValidateNamesTheFieldAndTheBadValue) {
  LocalizerOptions o;
  o.offset.max_gain = 12;
  Status s = o.Validate();
  EXPECT_EQ(s.context(), "offset.max_gain");
  EXPECT_NE(s.message().find("12"), std::string::npos) << s;
  // What no single range says, by hand.
  o = LocalizerOptions();
  o.offset.gain_step = 0.001;
  EXPECT_EQ(o.Validate().context(), "offset.gain_step");
  o = LocalizerOptions();
  o.sorensen.min_rssi_dbm = -10;
  EXPECT_EQ(o.Validate().context(), "sorensen.min_rssi_dbm");
  o = LocalizerOptions();
  o.kl.single_scan_smoothing->floor_fraction = 0.9;
  EXPECT_EQ(o.Validate().context(), "kl.single_scan_smoothing.floor_fraction");
  o.kl.single_scan_smoothing.reset();
  EXPECT_TRUE(o.Validate().ok());
}

TEST(CalibrationOptionsSchemaTest, ChecksTheFieldsAndTheirRelation) {
  CalibrationOptions o;
  o.min_queries = 30;  // Within its range, but above history_queries (20).
  Status s = o.Validate();
  EXPECT_EQ(s.context(), "min_queries");
  EXPECT_NE(s.message().find("20"), std::string::npos) << s;
  o = CalibrationOptions();
  o.prior_gain_std = 0;
  EXPECT_EQ(o.Validate().context(), "prior_gain_std");
  // Inside an evaluation's options, under "calibration".
  EvaluationOptions e;
  e.calibration.max_match_cost_db2 = -1;
  EXPECT_EQ(e.Validate().context(), "calibration: max_match_cost_db2");
  auto read = EvaluationOptions::Schema().Read(nlohmann::json::parse(
      R"({"device_levels": "calibrate", "calibration": {"fit_gain": false}})"));
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->device_levels, EvaluationOptions::DeviceLevels::kCalibrate);
  EXPECT_FALSE(read->calibration.fit_gain);
  EXPECT_EQ(read->methods, AllMethods());
}

TEST(TrackerOptionsSchemaTest, OffersTheMethodByName) {
  auto o = TrackerOptions::Schema().Read(
      nlohmann::json::parse(R"({"method": "horus", "speed_mps": 0.23})"));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->method, Method::kHorus);
  EXPECT_EQ(o->speed_mps, 0.23);
  TrackerOptions bad;
  bad.temperature = 0.5;
  EXPECT_EQ(bad.Validate().context(), "temperature");
}

}  // namespace
}  // namespace rfs::fingerprint
