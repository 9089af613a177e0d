#include "core/options.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <numbers>

namespace rfs {
namespace {

enum class Mode { kFast, kExact };

struct Inner {
  double sigma_m = 0.1;
  int stop_count = 1000;
};

struct Options {
  double range_m = 5.0;
  bool coast = true;
  std::string source = "auto";
  Mode mode = Mode::kExact;
  double turn_rad = std::numbers::pi / 2;
  int samples = 10;
  Inner inner;
};

const OptionSchema<Options>& Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<Options>();
    s->Add("range_m",
           RFS_OPTION_FIELD(range_m),
           {.unit = "m", .min = 0.5, .max = 20, .doc = "Switch range."})
        .Add("coast", RFS_OPTION_FIELD(coast), {.doc = "Coast."})
        .AddChoice("source",
                   RFS_OPTION_FIELD(source),
                   {"auto", "commands"},
                   "Which odometry.")
        .AddEnum("mode",
                 RFS_OPTION_FIELD(mode),
                 std::vector<std::pair<std::string, Mode>>{
                     {"fast", Mode::kFast}, {"exact", Mode::kExact}},
                 "How.")
        .Add("turn_deg",
             RFS_OPTION_FIELD(turn_rad),
             {.unit = "deg",
              .min = 0,
              .max = 180,
              .doc = "Turn.",
              .to_option = 180 / std::numbers::pi,
              .from_option = std::numbers::pi / 180})
        .Add("samples",
             RFS_OPTION_FIELD(samples),
             {.min = 1, .max = 100, .doc = "Samples.", .input_default = true})
        .Add("inner.sigma_m",
             RFS_OPTION_FIELD(inner.sigma_m),
             {.unit = "m", .min = 0.001, .max = 2, .doc = "Spread."})
        .Add("inner.stop_count",
             RFS_OPTION_FIELD(inner.stop_count),
             {.min = 10, .max = 100000, .doc = "Draws."});
    return s;
  }();
  return *schema;
}

TEST(OptionSchemaTest, DefaultsComeFromTheStructAndReadBackUnchanged) {
  auto o = Schema().Read(nlohmann::json::object());
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->range_m, 5.0);
  EXPECT_EQ(o->mode, Mode::kExact);
  EXPECT_DOUBLE_EQ(o->turn_rad, std::numbers::pi / 2);
  // The input-default option's default is the sentinel, which Apply leaves.
  EXPECT_EQ(o->samples, 10);
  const nlohmann::json written = Schema().Write(Schema().Defaults());
  EXPECT_EQ(written["turn_deg"].get<double>(), 90.0);
  EXPECT_EQ(written["samples"].get<int>(), -1);
  EXPECT_EQ(written["inner"]["stop_count"].get<int>(), 1000);
  EXPECT_EQ(written["mode"].get<std::string>(), "exact");
}

TEST(OptionSchemaTest, ReadsNestedOptionsIntoTheFields) {
  auto o = Schema().Read(nlohmann::json::parse(
      R"({"range_m": 2, "mode": "fast", "turn_deg": 45, "samples": 3,
          "inner": {"sigma_m": 0.5}})"));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->range_m, 2.0);
  EXPECT_EQ(o->mode, Mode::kFast);
  EXPECT_DOUBLE_EQ(o->turn_rad, std::numbers::pi / 4);
  EXPECT_EQ(o->samples, 3);
  EXPECT_EQ(o->inner.sigma_m, 0.5);
  EXPECT_EQ(o->inner.stop_count, 1000);
  // Written back from the struct, the values are the ones read.
  const nlohmann::json again = Schema().Write(Schema().ValuesOf(*o));
  EXPECT_EQ(again["inner"]["sigma_m"].get<double>(), 0.5);
  EXPECT_EQ(again["mode"].get<std::string>(), "fast");
  EXPECT_DOUBLE_EQ(again["turn_deg"].get<double>(), 45.0);
}

TEST(OptionSchemaTest, RefusesWhatTheDescriptionDoesNotAllowNamingIt) {
  const auto error = [](const char* text) {
    return Schema().Read(nlohmann::json::parse(text)).status();
  };
  const Status unknown = error(R"({"inner": {"sigma": 1}})");
  EXPECT_EQ(unknown.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(unknown.ToString().find("inner.sigma"), std::string::npos);
  EXPECT_NE(unknown.ToString().find("inner.sigma_m"), std::string::npos)
      << "the known options are listed: " << unknown;
  const Status type = error(R"({"coast": 1})");
  EXPECT_NE(type.ToString().find("coast"), std::string::npos);
  EXPECT_NE(type.ToString().find("must be a boolean: 1"), std::string::npos);
  const Status range = error(R"({"range_m": 30})");
  EXPECT_NE(range.ToString().find("range_m"), std::string::npos);
  EXPECT_NE(range.ToString().find("30"), std::string::npos);
  const Status choice = error(R"({"source": "gps"})");
  EXPECT_NE(choice.ToString().find("'gps' is not one of auto, commands"),
            std::string::npos);
  EXPECT_EQ(error(R"({"samples": 2.5})").code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(error(R"({"samples": 0})").code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(error("[1]").code(), StatusCode::kInvalidArgument);
}

TEST(OptionSchemaTest, ValidatesAStructBuiltInCode) {
  Options o;
  EXPECT_TRUE(Schema().Validate(o).ok());
  o.inner.sigma_m = 3;
  const Status s = Schema().Validate(o);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.ToString().find("inner.sigma_m"), std::string::npos);
  EXPECT_NE(s.ToString().find("3"), std::string::npos);
}

TEST(OptionSchemaTest, DescribesEveryOptionOnce) {
  const nlohmann::json table = Schema().Describe();
  ASSERT_EQ(table.size(), Schema().size());
  EXPECT_EQ(table[0]["name"], "range_m");
  EXPECT_EQ(table[0]["unit"], "m");
  EXPECT_EQ(table[0]["min"], 0.5);
  EXPECT_EQ(table[0]["max"], 20);
  EXPECT_EQ(table[0]["default"], 5.0);
  EXPECT_EQ(table[0]["description"], "Switch range.");
  EXPECT_EQ(table[3]["choices"], nlohmann::json({"fast", "exact"}));
  EXPECT_EQ(table[5]["input_default"], -1);
  EXPECT_FALSE(table[1].contains("min"));
}

TEST(OptionSchemaTest, ConcatenatedListsParseBothParts) {
  OptionSchema<Inner> extra;
  extra.Add("extra.sigma_m",
            RFS_OPTION_FIELD(sigma_m),
            {.unit = "m", .min = 0, .max = 1, .doc = "More."});
  const OptionList both = Schema().Concat(extra);
  auto values = both.Parse(
      nlohmann::json::parse(R"({"range_m": 3, "extra": {"sigma_m": 0.25}})"));
  ASSERT_TRUE(values.ok()) << values.status();
  ASSERT_EQ(values->size(), Schema().size() + 1);
  OptionValues tail(values->begin() + Schema().size(), values->end());
  Inner inner;
  extra.Apply(tail, inner);
  EXPECT_EQ(inner.sigma_m, 0.25);
  EXPECT_EQ(std::get<double>((*values)[0]), 3.0);
}

TEST(OptionSchemaTest, OffersADurationInSeconds) {
  struct Timing {
    Duration max_gap = Duration::FromMilliseconds(20);
  };
  OptionSchema<Timing> schema;
  schema.Add("max_gap_s",
             RFS_OPTION_FIELD(max_gap),
             {.unit = "s", .min = 0, .max = 10, .doc = "Gap."});
  EXPECT_EQ(schema.Describe()[0]["type"], "number");
  EXPECT_EQ(schema.Describe()[0]["default"], 0.02);
  auto t = schema.Read(nlohmann::json::parse(R"({"max_gap_s": 1.5})"));
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->max_gap.ns(), 1'500'000'000);
  EXPECT_EQ(schema.Write(schema.ValuesOf(*t))["max_gap_s"], 1.5);
  t->max_gap = Duration::FromSeconds(-1);
  EXPECT_EQ(schema.Validate(*t, "Timing").context(), "Timing.max_gap_s");
}

}  // namespace
}  // namespace rfs
