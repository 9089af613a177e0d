#include "fingerprint/device_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "fingerprint/testing/synthetic.h"

namespace rfs::fingerprint {
namespace {

// A phone that reads -60 + gain (rssi + 60) + offset and hears nothing
// below its threshold.
WifiScan AsPhone(WifiScan scan, double offset, double gain, double threshold) {
  std::erase_if(scan.readings, [&](WifiReading& r) {
    r.rssi_dbm = std::round(-60 + gain * (r.rssi_dbm + 60) + offset);
    return r.rssi_dbm < threshold;
  });
  return scan;
}

class DeviceCalibrationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    radio_ = testing::RandomRadio(30, 60, 20, 4);
    auto localizer =
        Localizer::Create(testing::GridMap(radio_, 120, 60, 20, 20, 5));
    ASSERT_TRUE(localizer.ok()) << localizer.status();
    localizer_ = std::make_unique<Localizer>(std::move(*localizer));
    std::mt19937_64 rng(9);
    std::uniform_real_distribution<double> x(2, 58), y(2, 18);
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector2d p(x(rng), y(rng));
      truth_.push_back(p);
      scans_.push_back(
          testing::SyntheticScan(radio_, Time::FromSeconds(i), p, rng));
    }
  }
  // KL's mean error over the queries after the first `skip`, each with the
  // calibrator's correction learned from the ones before.
  double MeanErrorAfter(int skip,
                        double offset,
                        double gain,
                        double threshold,
                        DeviceCalibrator* calibrator) {
    double sum = 0;
    int n = 0;
    for (size_t i = 0; i < scans_.size(); ++i) {
      const WifiScan phone = AsPhone(scans_[i], offset, gain, threshold);
      LocateOptions o;
      if (calibrator) o.correction = calibrator->state().correction;
      auto loc = localizer_->Locate({phone}, Method::kKl, o);
      EXPECT_TRUE(loc.ok()) << loc.status();
      if (static_cast<int>(i) >= skip && loc.ok()) {
        sum += (loc->position_m - truth_[i]).norm();
        ++n;
      }
      if (calibrator) {
        EXPECT_TRUE(calibrator->Observe(*localizer_, {phone}).ok());
      }
    }
    return sum / n;
  }

  testing::SyntheticRadio radio_;
  std::unique_ptr<Localizer> localizer_;
  std::vector<Eigen::Vector2d> truth_;
  std::vector<WifiScan> scans_;
};

TEST_F(DeviceCalibrationTest, OneQuerysOffsetIsFoundWithoutItsLevels) {
  // The comparison of differences: a query read 8 dB low is matched by its
  // pattern, and its offset comes out of the match.
  double sum = 0, sum2 = 0;
  for (int i = 0; i < 50; ++i) {
    auto e = localizer_->EstimateOffset({AsPhone(scans_[i], -8, 1, -95)});
    ASSERT_TRUE(e.ok()) << e.status();
    // Pairs of the APs both heard, less those near the query's weakest
    // reading (censored by its threshold).
    EXPECT_GE(e->pairs.size(), 3u);
    EXPECT_LE(e->pairs.size(), static_cast<size_t>(e->common_aps));
    // -20 .. 20 dB by 1, gains 0.7 .. 1.4 by 0.05.
    EXPECT_EQ(e->likelihood.offsets, 41);
    EXPECT_EQ(e->likelihood.gains, 15);
    EXPECT_EQ(e->likelihood.per_scan.size(), 41u * 15u);
    sum += e->offset_db;
    sum2 += e->offset_db * e->offset_db;
  }
  const double mean = sum / 50, std = std::sqrt(sum2 / 50 - mean * mean);
  std::printf("one query's offset: mean %.2f dB, std %.2f dB\n", mean, std);
  EXPECT_NEAR(mean, -8, 0.5);
  EXPECT_LT(std, 2.0);
  // No site shares 3 APs with a query of unknown APs.
  WifiScan stranger;
  stranger.readings.push_back({Bssid(0x0a0b0c0d0e0fULL), "", 0, -50, {}});
  EXPECT_EQ(localizer_->EstimateOffset({stranger}).status().code(),
            StatusCode::kFailedPrecondition);
}

TEST_F(DeviceCalibrationTest, TwentyQueriesCalibrateAnOffsetAndGain) {
  auto calibrator = DeviceCalibrator::Create();
  ASSERT_TRUE(calibrator.ok());
  // A calibrated phone, and one 6 dB loud with a 1.1 gain (that hears all
  // the map's APs: a threshold of -95 dBm is -97.3 dBm in the map's levels)
  // as it is, and calibrated online from its queries.
  const double reference = MeanErrorAfter(20, 0, 1, -95, nullptr);
  const double raw = MeanErrorAfter(20, 6, 1.1, -95, nullptr);
  const double calibrated = MeanErrorAfter(20, 6, 1.1, -95, &*calibrator);
  std::printf(
      "KL mean error: reference %.3f m, uncalibrated %.3f m, "
      "calibrated online %.3f m\n",
      reference,
      raw,
      calibrated);
  // Measured: 1.021 m, 3.895 m and 1.242 m; the fit 1.090 and 6.07 dB.
  // The likelihood mixes the best sites of each query, so a query between
  // sites does not pair its readings with one site's means (a least-squares
  // slope over such pairs shrinks by their scatter: 1.044 before).
  EXPECT_GT(raw, 3 * reference);
  EXPECT_LT(calibrated, 1.3 * reference);
  const CalibrationState& s = calibrator->state();
  EXPECT_EQ(s.queries, 20);  // The history.
  EXPECT_TRUE(s.gain_fitted);
  EXPECT_TRUE(s.calibrated);
  std::printf("fitted: offset %.2f dB, gain %.3f\n",
              s.correction.offset_db,
              s.correction.gain);
  EXPECT_NEAR(s.correction.gain, 1.1, 0.03);
  EXPECT_NEAR(s.correction.offset_db, 6, 0.5);
  calibrator->Reset();
  EXPECT_EQ(calibrator->state().queries, 0);
  EXPECT_EQ(calibrator->state().correction.offset_db, 0);
  EXPECT_EQ(calibrator->state().correction.gain, 1);
}

TEST_F(DeviceCalibrationTest, APhoneReadLikeTheScannerKeepsItsLevels) {
  // The survey's own levels, heard down to -95 dBm: no reading is chosen by
  // its level, so the fit is not pulled high by the APs the query heard
  // well (the best site's pairs above the query's weakest reading gave
  // about +1 dB).
  auto calibrator = DeviceCalibrator::Create();
  ASSERT_TRUE(calibrator.ok());
  const double reference = MeanErrorAfter(20, 0, 1, -95, nullptr);
  const double calibrated = MeanErrorAfter(20, 0, 1, -95, &*calibrator);
  const LevelCorrection& c = calibrator->state().correction;
  std::printf("as it is %.3f m, calibrated online %.3f m (%.2f dB, %.3f)\n",
              reference,
              calibrated,
              c.offset_db,
              c.gain);
  // Measured 1.021 m and 1.086 m, the fit 0.12 dB and 0.989.
  EXPECT_NEAR(c.offset_db, 0, 0.5);
  EXPECT_NEAR(c.gain, 1, 0.03);
  EXPECT_LT(calibrated, 1.1 * reference);
}

TEST_F(DeviceCalibrationTest, TheCorrectionWaitsForQueriesAndStaysBounded) {
  CalibrationOptions o;
  o.min_queries = 3;
  o.max_offset_db = 5;
  o.fit_gain = false;
  auto calibrator = DeviceCalibrator::Create(o);
  ASSERT_TRUE(calibrator.ok());
  for (int i = 0; i < 2; ++i)
    ASSERT_TRUE(
        *calibrator->Observe(*localizer_, {AsPhone(scans_[i], -12, 1, -99)}));
  EXPECT_EQ(calibrator->state().correction.offset_db, 0);  // Not yet.
  ASSERT_TRUE(
      *calibrator->Observe(*localizer_, {AsPhone(scans_[2], -12, 1, -99)}));
  EXPECT_EQ(calibrator->state().correction.offset_db, -5);  // The bound.
  EXPECT_EQ(calibrator->state().correction.gain, 1);
  // A query of APs the map lacks teaches nothing.
  WifiScan stranger;
  stranger.readings.push_back({Bssid(0x0a0b0c0d0e0fULL), "", 0, -50, {}});
  EXPECT_FALSE(*calibrator->Observe(*localizer_, {stranger}));
  EXPECT_EQ(calibrator->state().queries, 3);

  o.history_queries = 0;
  EXPECT_EQ(DeviceCalibrator::Create(o).status().context(), "history_queries");
  o = CalibrationOptions();
  o.min_gain = 1.2;
  EXPECT_EQ(DeviceCalibrator::Create(o).status().context(), "min_gain");
}

TEST(LevelCorrectionTest, UndoesThePhonesTransfer) {
  const LevelCorrection c{-8, 1.2};
  WifiScan scan;
  scan.readings.push_back({Bssid(1), "", 0, -60 + 1.2 * (-70 + 60) - 8, {}});
  EXPECT_NEAR(c.Apply({scan})[0].readings[0].rssi_dbm, -70, 1e-9);
}

}  // namespace
}  // namespace rfs::fingerprint
