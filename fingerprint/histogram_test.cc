#include "fingerprint/histogram.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <vector>

namespace rfs::fingerprint {
namespace {

TEST(HistogramOptionsTest, BinsCoverZeroToEightyDbInTwoDbSteps) {
  HistogramOptions o;
  EXPECT_EQ(o.bins(), 40);
  EXPECT_EQ(o.BinOf(-5), 0);  // Below 0 dB: the first bin.
  EXPECT_EQ(o.BinOf(0), 0);
  EXPECT_EQ(o.BinOf(1.99), 0);
  EXPECT_EQ(o.BinOf(2), 1);
  EXPECT_EQ(o.BinOf(79.9), 39);
  EXPECT_EQ(o.BinOf(120), 39);  // At or above 80 dB: the last bin.
  EXPECT_TRUE(o.Validate().ok());
}

TEST(HistogramOptionsTest, ValidateNamesTheField) {
  HistogramOptions o;
  o.bin_width_db = 0;
  EXPECT_EQ(o.Validate().context(), "histogram.bin_width_db");
  o = HistogramOptions();
  o.default_noise_floor_dbm = 10;
  EXPECT_EQ(o.Validate().context(), "histogram.default_noise_floor_dbm");
  SmoothingOptions s;
  s.floor_fraction = 0;
  EXPECT_EQ(s.Validate().context(), "smoothing.floor_fraction");
}

TEST(HistogramTest, SnrUsesTheReportedNoiseFloorOrTheConfiguredOne) {
  HistogramOptions o;
  WifiReading r;
  r.rssi_dbm = -60;
  EXPECT_DOUBLE_EQ(SnrDb(r, o), 40);  // -60 - (-100).
  r.noise_dbm = -95;
  EXPECT_DOUBLE_EQ(SnrDb(r, o), 35);
}

double Sum(const std::vector<float>& p) {
  return std::accumulate(p.begin(), p.end(), 0.0);
}

TEST(SmoothedDistributionTest, NotHeardProbabilityFollowsTheBetaPrior) {
  SmoothingOptions s;  // Priors 0.5 and 0.5.
  std::vector<float> counts(40, 0.0f);
  counts[20] = 3;  // 3 of 6 scans heard the AP, all in bin 20.
  std::vector<float> p(41);
  SmoothedDistribution(counts, 3, 6, s, 2.0, p);
  EXPECT_NEAR(p[0], (3 + 0.5) / (6 + 1.0), 1e-6);
  EXPECT_NEAR(Sum(p), 1.0, 1e-5);
  // The kernel density puts most heard mass at and next to bin 20.
  EXPECT_GT(p[21], p[20]);
  EXPECT_GT(p[21], p[22]);
  EXPECT_NEAR(p[20], p[22], 1e-7);
  // Every outcome is possible (the floor), far bins the least.
  for (float v : p) EXPECT_GT(v, 0.0f);
  EXPECT_LT(p[1], 0.001);
}

TEST(SmoothedDistributionTest, NeverHeardSpreadsTheHeardMassUniformly) {
  SmoothingOptions s;
  std::vector<float> counts(40, 0.0f);
  std::vector<float> p(41);
  SmoothedDistribution(counts, 0, 6, s, 2.0, p);
  EXPECT_NEAR(p[0], 6.5 / 7.0, 1e-6);
  for (int b = 1; b <= 40; ++b) EXPECT_NEAR(p[b], (0.5 / 7.0) / 40, 1e-8);
}

TEST(SmoothedDistributionTest, KernelKeepsMassAtTheAxisEnds) {
  SmoothingOptions s;
  s.kde_bandwidth_db = 6;
  std::vector<float> counts(40, 0.0f);
  counts[0] = 10;
  counts[39] = 10;
  std::vector<float> p(41);
  SmoothedDistribution(counts, 20, 20, s, 2.0, p);
  EXPECT_NEAR(Sum(p), 1.0, 1e-5);
  EXPECT_GT(p[1], p[3]);
  EXPECT_GT(p[40], p[38]);
}

TEST(SmoothedDistributionTest, ZeroBandwidthKeepsTheRawHistogramPlusFloor) {
  SmoothingOptions s;
  s.kde_bandwidth_db = 0;
  s.floor_fraction = 0.1;
  std::vector<float> counts(40, 0.0f);
  counts[5] = 4;
  std::vector<float> p(41);
  SmoothedDistribution(counts, 4, 4, s, 2.0, p);
  const double heard = 1 - p[0];
  EXPECT_NEAR(p[6], heard * (0.9 + 0.1 / 40), 1e-6);
  EXPECT_NEAR(p[7], heard * 0.1 / 40, 1e-7);
}

}  // namespace
}  // namespace rfs::fingerprint
