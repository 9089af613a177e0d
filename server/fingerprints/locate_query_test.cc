// The /locate body parser: the one-pass reader of the common form gives the
// same query as the document path, and every malformed body gets the
// document path's error with its field.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "server/fingerprints/fingerprint_api.h"
#include "server/fingerprints/locator.h"

namespace rfs::server::fingerprints {
namespace {

using nlohmann::json;

void ExpectSameQuery(const fingerprints::LocateQuery& a,
                     const fingerprints::LocateQuery& b) {
  EXPECT_EQ(a.map_id, b.map_id);
  EXPECT_EQ(a.method, b.method);
  ASSERT_EQ(a.scans.size(), b.scans.size());
  for (size_t i = 0; i < a.scans.size(); ++i) {
    EXPECT_EQ(a.scans[i].t_ns, b.scans[i].t_ns) << i;
    ASSERT_EQ(a.scans[i].readings.size(), b.scans[i].readings.size()) << i;
    for (size_t j = 0; j < a.scans[i].readings.size(); ++j) {
      const auto& x = a.scans[i].readings[j];
      const auto& y = b.scans[i].readings[j];
      EXPECT_EQ(x.bssid, y.bssid);
      EXPECT_EQ(x.rssi_dbm, y.rssi_dbm);
      EXPECT_EQ(x.noise_dbm, y.noise_dbm);
    }
  }
}

json RandomBody(std::mt19937_64& rng, int variant) {
  std::uniform_int_distribution<int> byte(0, 255), count(1, 60), scans(1, 4);
  std::uniform_real_distribution<double> rssi(-99, -30);
  json readings = json::array();
  const int n_scans = scans(rng);
  for (int s = 0; s < n_scans; ++s) {
    const int n = count(rng);
    for (int r = 0; r < n; ++r) {
      char bssid[18];
      std::snprintf(bssid,
                    sizeof bssid,
                    variant % 2 ? "%02X-%02X-%02X-%02X-%02X-%02X"
                                : "%02x:%02x:%02x:%02x:%02x:%02x",
                    byte(rng),
                    byte(rng),
                    byte(rng),
                    byte(rng),
                    byte(rng),
                    byte(rng));
      json reading = {{"bssid", bssid}};
      // Integers and fractions, with and without the optional fields.
      if (r % 3 == 0) {
        reading["rssi_dbm"] = -static_cast<int>(-rssi(rng));
      } else {
        reading["rssi_dbm"] = rssi(rng);
      }
      if (variant != 2) reading["t"] = 1.7e9 + 0.001 * (s * 997);
      if (r % 4 == 1) reading["noise_dbm"] = -95.5;
      if (r % 5 == 2) reading["ssid"] = "office";
      if (r % 7 == 3) reading["freq_mhz"] = 2437;
      readings.push_back(std::move(reading));
    }
  }
  json body = {{"readings", readings}};
  if (variant == 0) body["map"] = "12";
  if (variant == 1) body["map_id"] = 7;
  if (variant != 3) body["method"] = variant == 1 ? "horus" : "kl";
  return body;
}

TEST(LocateQueryTextTest, OnePassReaderEqualsTheDocumentPath) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < 40; ++i) {
    const json body = RandomBody(rng, i % 4);
    auto fast = ParseLocateQueryText(body.dump());
    auto slow = ParseLocateQuery(body);
    ASSERT_TRUE(fast.ok()) << fast.status() << " " << body.dump();
    ASSERT_TRUE(slow.ok()) << slow.status();
    ExpectSameQuery(*fast, *slow);
  }
  // Readings at one time form one scan, in time order.
  auto q = ParseLocateQueryText(
      R"({"readings": [{"bssid": "aa:bb:cc:dd:ee:01", "rssi_dbm": -50, "t": 2},
                       {"bssid": "aa:bb:cc:dd:ee:02", "rssi_dbm": -60, "t": 1},
                       {"bssid": "AA:BB:CC:DD:EE:03", "rssi_dbm": -70, "t": 2}]})");
  ASSERT_TRUE(q.ok()) << q.status();
  ASSERT_EQ(q->scans.size(), 2u);
  EXPECT_EQ(q->scans[0].t_ns, 1'000'000'000);
  ASSERT_EQ(q->scans[1].readings.size(), 2u);
  EXPECT_EQ(q->scans[1].readings[1].bssid, "aa:bb:cc:dd:ee:03");
  EXPECT_FALSE(q->map_id.has_value());
  EXPECT_EQ(q->method, "kl");
}

TEST(LocateQueryTextTest, MalformedBodiesGetTheFieldOfTheirError) {
  const std::string ok_reading =
      R"({"bssid": "aa:bb:cc:dd:ee:ff", "rssi_dbm": -50})";
  struct Case {
    std::string body;
    std::string field;
  };
  const std::vector<Case> cases = {
      {"not json", "body"},
      {R"({"readings": [)" + ok_reading + "]} trailing", "body"},
      {"[1, 2]", "body"},
      {R"({"readings": []})", "readings"},
      {R"({"map": "", "readings": [)" + ok_reading + "]}", "map"},
      {R"({"map": 1.5, "readings": [)" + ok_reading + "]}", "map"},
      {R"({"method": "nearest", "readings": [)" + ok_reading + "]}", "method"},
      {R"({"method": 3, "readings": [)" + ok_reading + "]}", "method"},
      {R"({"where": 1, "readings": [)" + ok_reading + "]}", "where"},
      {R"({"readings": [)" + ok_reading +
           R"(, {"bssid": "zz", "rssi_dbm": -1}]})",
       "readings[1].bssid"},
      {R"({"readings": [{"bssid": "aa:bb:cc:dd:ee:ff"}]})",
       "readings[0].rssi_dbm"},
      {R"({"readings": [{"bssid": "aa:bb:cc:dd:ee:ff", "rssi_dbm": 5}]})",
       "readings[0].rssi_dbm"},
      {R"({"readings": [{"bssid": "aa:bb:cc:dd:ee:ff", "rssi_dbm": "-5"}]})",
       "readings[0].rssi_dbm"},
      {R"({"readings": [{"bssid": "aa:bb:cc:dd:ee:ff", "rssi_dbm": -5, "t": 1e12}]})",
       "readings[0].t"},
      {R"({"readings": [{"bssid": "aa:bb:cc:dd:ee:ff", "rssi_dbm": -5, "noise_dbm": 3}]})",
       "readings[0].noise_dbm"},
      {R"({"readings": [{"bssid": "aa:bb:cc:dd:ee:ff", "rssi_dbm": -5, "x": 3}]})",
       "readings[0].x"},
      {R"({"readings": [)" + ok_reading + R"(], "scans": []})", "scans"},
  };
  for (const Case& c : cases) {
    auto q = ParseLocateQueryText(c.body);
    ASSERT_FALSE(q.ok()) << c.body;
    EXPECT_EQ(q.status().code(), StatusCode::kInvalidArgument) << c.body;
    EXPECT_EQ(q.status().context(), c.field) << c.body << ": " << q.status();
  }
  // The viewer's form goes through the document path and still parses.
  auto q = ParseLocateQueryText(
      R"({"map_id": "3", "scans": [{"t_ns": 5, "readings": [)" + ok_reading +
      "]}]}");
  ASSERT_TRUE(q.ok()) << q.status();
  ASSERT_EQ(q->scans.size(), 1u);
  EXPECT_EQ(q->scans[0].t_ns, 5);
  EXPECT_EQ(q->map_id, "3");
  // A repeated key keeps the last value, as the document does.
  q = ParseLocateQueryText(
      R"({"readings": [{"bssid": "aa:bb:cc:dd:ee:ff", "rssi_dbm": -5, "rssi_dbm": -7}]})");
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(q->scans[0].readings[0].rssi_dbm, -7);
}

}  // namespace
}  // namespace rfs::server::fingerprints
