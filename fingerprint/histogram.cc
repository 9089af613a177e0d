#include "fingerprint/histogram.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace rfs::fingerprint {

int HistogramOptions::bins() const {
  return std::max(
      1, static_cast<int>(std::ceil(max_snr_db / bin_width_db - 1e-9)));
}

int HistogramOptions::BinOf(double snr_db) const {
  const int b = static_cast<int>(std::floor(snr_db / bin_width_db));
  return std::clamp(b, 0, bins() - 1);
}

double SnrDb(const WifiReading& reading, const HistogramOptions& options) {
  const double noise =
      reading.noise_dbm.value_or(options.default_noise_floor_dbm);
  return reading.rssi_dbm - noise;
}

SmoothedSupport SmoothedDistribution(std::span<const float> counts,
                                     double heard,
                                     double scans,
                                     const SmoothingOptions& smoothing,
                                     double bin_width_db,
                                     std::span<float> out) {
  const int bins = static_cast<int>(counts.size());
  const double unheard = std::max(0.0, scans - heard);
  const double p_not_heard =
      (unheard + smoothing.not_heard_prior) /
      (scans + smoothing.not_heard_prior + smoothing.heard_prior);
  const double heard_mass = 1.0 - p_not_heard;
  out[0] = static_cast<float>(p_not_heard);
  const double uniform = 1.0 / bins;
  SmoothedSupport support;
  if (!(heard > 0)) {
    for (int b = 0; b < bins; ++b)
      out[b + 1] = static_cast<float>(heard_mass * uniform);
    support.floor_p = out[1];
    support.floor_ln_p = std::log(support.floor_p);
    return support;
  }
  // Kernel density over bin centres: each bin's count spreads over its
  // neighbours with Gaussian weights (normalised per source bin, so mass is
  // kept; what falls beyond the axis folds back into the end bins).
  // Per thread, reused: a localiser smooths every AP of every query.
  thread_local std::vector<double> density;
  thread_local std::vector<double> kernel;
  thread_local double kernel_h_bins = -1;
  thread_local double kernel_sum = 0;
  density.assign(static_cast<size_t>(bins), 0.0);
  const double h_bins = smoothing.kde_bandwidth_db / bin_width_db;
  if (h_bins < 1e-3) {
    for (int b = 0; b < bins; ++b) density[b] = counts[b];
  } else {
    const int reach = static_cast<int>(std::ceil(4 * h_bins));
    if (h_bins != kernel_h_bins) {
      kernel.assign(static_cast<size_t>(2 * reach + 1), 0.0);
      kernel_sum = 0;
      for (int d = -reach; d <= reach; ++d) {
        kernel[d + reach] = std::exp(-0.5 * (d / h_bins) * (d / h_bins));
        kernel_sum += kernel[d + reach];
      }
      kernel_h_bins = h_bins;
    }
    for (int b = 0; b < bins; ++b) {
      if (counts[b] == 0) continue;
      for (int d = -reach; d <= reach; ++d) {
        const int t = std::clamp(b + d, 0, bins - 1);
        density[t] += counts[b] * kernel[d + reach] / kernel_sum;
      }
    }
  }
  double total = 0;
  for (double v : density) total += v;
  const double keep = 1.0 - smoothing.floor_fraction;
  const double floor_p = smoothing.floor_fraction * uniform;
  support.floor_p = static_cast<float>(heard_mass * floor_p);
  support.floor_ln_p = std::log(support.floor_p);
  for (int b = 0; b < bins; ++b) {
    if (density[b] > 0) {
      if (support.first_bin < 0) support.first_bin = b;
      support.last_bin = b;
      out[b + 1] = static_cast<float>(heard_mass *
                                      (keep * density[b] / total + floor_p));
    } else {
      out[b + 1] = support.floor_p;
    }
  }
  return support;
}

}  // namespace rfs::fingerprint
