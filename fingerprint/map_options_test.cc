#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fingerprint/histogram.h"
#include "fingerprint/map_builder.h"
#include "fingerprint/map_change.h"

namespace rfs::fingerprint {
namespace {

TEST(MapOptionsSchemaTest, DefaultsLieWithinTheirRanges) {
  EXPECT_TRUE(HistogramOptions().Validate().ok());
  EXPECT_TRUE(SmoothingOptions().Validate().ok());
  EXPECT_TRUE(MapBuilderOptions().Validate().ok());
  EXPECT_TRUE(ReferenceMapOptions().Validate().ok());
  EXPECT_TRUE(CombineOptions().Validate().ok());
  EXPECT_TRUE(ChangeOptions().Validate().ok());
}

TEST(MapOptionsSchemaTest, AMapBuildOffersTheHistogramUnderItsName) {
  const auto& schema = MapBuilderOptions::Schema();
  std::vector<std::string> names;
  for (const OptionInfo& o : schema.info()) names.push_back(o.name);
  EXPECT_EQ(names,
            (std::vector<std::string>{"site_spacing_m",
                                      "window_s",
                                      "min_scans_per_site",
                                      "max_pose_gap_s",
                                      "histogram.bin_width_db",
                                      "histogram.max_snr_db",
                                      "histogram.default_noise_floor_dbm"}));
  auto o = schema.Read(nlohmann::json::parse(
      R"({"window_s": 20, "histogram": {"bin_width_db": 4}})"));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->window_s, 20);
  EXPECT_EQ(o->histogram.bin_width_db, 4);
  EXPECT_EQ(o->histogram.bins(), 20);
  const Status range =
      schema.Read(nlohmann::json::parse(R"({"histogram": {"max_snr_db": 5}})"))
          .status();
  EXPECT_EQ(range.context(), "histogram.max_snr_db");
  EXPECT_EQ(range.message(), "out of range [10.0, 200.0]: 5.0") << range;
}

TEST(MapOptionsSchemaTest, CrossFieldChecksStayByHand) {
  HistogramOptions o;
  o.bin_width_db = 20;
  o.max_snr_db = 15;  // Each in range, but below one bin.
  EXPECT_EQ(o.Validate().context(), "histogram.max_snr_db");
  o = HistogramOptions();
  o.bin_width_db = 0.5;
  o.max_snr_db = 200;  // 400 bins.
  const Status bins = o.Validate();
  EXPECT_EQ(bins.context(), "histogram.bin_width_db");
  EXPECT_NE(bins.message().find("400 bins"), std::string::npos) << bins;
  MapBuilderOptions m;
  m.building = "";
  EXPECT_EQ(m.Validate().context(), "building");
  m = MapBuilderOptions();
  m.histogram.default_noise_floor_dbm = -20;
  EXPECT_EQ(m.Validate().context(), "histogram.default_noise_floor_dbm");
}

TEST(MapOptionsSchemaTest, CombineAndChangeOptionsNameTheField) {
  CombineOptions c;
  c.half_life_days = 0;
  EXPECT_EQ(c.Validate().context(), "half_life_days");
  c = CombineOptions();
  c.weights = {1, -1};
  EXPECT_EQ(c.Validate().context(), "weights[1]");
  // Written as the server stores a combination's options.
  c = CombineOptions();
  c.weighting = CombineWeighting::kChosen;
  const nlohmann::json written =
      CombineOptions::Schema().Write(CombineOptions::Schema().ValuesOf(c));
  EXPECT_EQ(written, nlohmann::json::parse(R"({"weighting": "chosen",
                                      "half_life_days": 30.0,
                                      "merge_radius_m": 1.0})"));
  ChangeOptions d;
  d.min_heard_fraction = 0;
  EXPECT_EQ(d.Validate().context(), "min_heard_fraction");
  d = ChangeOptions();
  d.shift_threshold_db = 1000;
  EXPECT_NE(d.Validate().message().find("1000"), std::string::npos);
}

}  // namespace
}  // namespace rfs::fingerprint
