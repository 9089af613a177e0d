#ifndef RFS_FINGERPRINT_HISTOGRAM_H_
#define RFS_FINGERPRINT_HISTOGRAM_H_

#include <span>
#include <vector>

#include "core/options.h"
#include "core/records.h"
#include "core/status.h"

namespace rfs::fingerprint {

// How SNR values are binned (paper section IV-B: 2 dB bins over 0-80 dB).
// SNR = rssi_dbm - noise_dbm, with a configured noise floor when the scanner
// reports none. Values below 0 dB go to the first bin, values at or above
// max_snr_db to the last.
struct HistogramOptions {
  // Raising it gives fewer, fuller bins (coarser distributions, less noise
  // from small windows); lowering it resolves narrower peaks.
  double bin_width_db = 2.0;
  double max_snr_db = 80.0;
  // The noise floor assumed for readings without noise_dbm (phones report
  // none). -100 dBm puts the usual RSSI range (-100 .. -20 dBm) on the
  // 0-80 dB scale; raising it clips more weak readings into bin 0.
  double default_noise_floor_dbm = -100.0;

  int bins() const;
  // The bin of an SNR value.
  int BinOf(double snr_db) const;
  // The options' one description (fingerprint/map_options.cc).
  static const OptionSchema<HistogramOptions>& Schema();
  // InvalidArgument naming the field ("histogram.bin_width_db"): the
  // schema's ranges, then max_snr_db against the bin width and at most 256
  // bins.
  Status Validate() const;
};

// SNR of one reading, dB.
double SnrDb(const WifiReading& reading, const HistogramOptions& options);

// How a per-AP distribution over the outcomes {not heard, bin 0 .. bin B-1}
// is estimated from n scans of which h heard the AP (with per-bin counts c_b,
// sum h). Both fingerprints and queries go through this, so a 6-scan query
// and a 120-scan fingerprint are smoothed by the same rule:
//   p(not heard) = (n - h + not_heard_prior) / (n + not_heard_prior +
//                                               heard_prior)
//   p(bin b)     = (1 - p(not heard)) * [(1 - floor_fraction) * K(c)_b +
//                                        floor_fraction / B]
// where K(c) is the kernel density estimate of the readings: the counts
// convolved with a Gaussian of kde_bandwidth_db (in dB, over bin centres),
// normalised. With h = 0 the heard mass is spread uniformly. Every outcome
// thus has a positive probability, so the KL divergence is finite for APs
// heard on one side only, and its size there is governed by the priors: a
// 6-scan query that never heard an AP says "not heard" with probability
// (6 + 0.5) / 7 = 0.93 by default, not 1.
struct SmoothingOptions {
  // Pseudo-counts of the Beta prior on "heard at all". Raising them makes
  // heard / not-heard contrasts of small windows count for less.
  double not_heard_prior = 0.5;
  double heard_prior = 0.5;
  // Kernel density bandwidth over the SNR axis; 0 keeps the raw histogram.
  // Raising it blurs the distribution (robust to a few dB of device offset
  // or a sparse window); lowering it resolves sharper peaks. 2 dB (one bin)
  // was best on the UJI development split among 0-3 dB.
  double kde_bandwidth_db = 2.0;
  // Share of the heard mass spread uniformly over all bins, so that readings
  // far from every past reading are unlikely but possible. Raising it
  // forgives outliers but blunts the histograms (0.01 beat 0.03-0.2).
  double floor_fraction = 0.01;

  static const OptionSchema<SmoothingOptions>& Schema();
  // InvalidArgument naming the field ("smoothing.floor_fraction").
  Status Validate() const;
};

// Where a smoothed distribution differs from its uniform floor: bins
// first_bin..last_bin (0-based, of the B bins) carry kernel mass, every other
// bin has exactly floor_p. first_bin is -1 when no bin does (never heard).
// The localiser skips the bins where two distributions are both at their
// floors (their terms are equal).
struct SmoothedSupport {
  int first_bin = -1;
  int last_bin = -1;
  float floor_p = 0;
  float floor_ln_p = 0;  // std::log(floor_p), as the localiser's tables.
};

// Smoothed probabilities of the B + 1 outcomes, not-heard first, from the
// per-bin counts (size B, summing to `heard`) of `scans` scans. Writes into
// `out` (size B + 1). The counts may be weighted (combined maps).
SmoothedSupport SmoothedDistribution(std::span<const float> counts,
                                     double heard,
                                     double scans,
                                     const SmoothingOptions& smoothing,
                                     double bin_width_db,
                                     std::span<float> out);

}  // namespace rfs::fingerprint

#endif  // RFS_FINGERPRINT_HISTOGRAM_H_
