#ifndef RFS_FINGERPRINT_INTERNAL_LOCALIZER_COMPILED_H_
#define RFS_FINGERPRINT_INTERNAL_LOCALIZER_COMPILED_H_

// The Localizer's compiled map and what its methods share; private to the
// localizer's files (localizer*.cc), one per method family.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "fingerprint/localizer.h"

namespace rfs::fingerprint {
namespace internal {

inline constexpr double kInf = std::numeric_limits<double>::infinity();
// Width of the KL dot products over a site's support (Eigen's packet of
// floats on SSE2, the baseline x86-64 vector unit).
inline constexpr int kLanes = 4;
using Lanes = Eigen::Array<float, kLanes, 1>;

// A distribution's summary for the closed forms of the one-sided terms: its
// not-heard probability and sums over the heard bins.
struct DistSums {
  double nh = 0, ln_nh = 0;
  double a = 0;  // sum p ln p
  double m = 0;  // sum p
  double l = 0;  // sum ln p
};

inline DistSums Summarise(const float* p, const float* lnp, int bins) {
  DistSums d;
  d.nh = p[0];
  d.ln_nh = lnp[0];
  for (int b = 1; b <= bins; ++b) {
    d.a += static_cast<double>(p[b]) * lnp[b];
    d.m += p[b];
    d.l += lnp[b];
  }
  return d;
}

// The smoothed distribution of an AP never heard in n scans: not heard with
// p0, each of the B bins u (SmoothedDistribution with no counts).
struct Unheard {
  double p0 = 0, ln_p0 = 0, u = 0, ln_u = 0;
  double self = 0;  // sum y ln y = p0 ln p0 + B u ln u
};

inline Unheard MakeUnheard(double scans, const SmoothingOptions& s, int bins) {
  Unheard y;
  y.p0 =
      (scans + s.not_heard_prior) / (scans + s.not_heard_prior + s.heard_prior);
  y.u = (1 - y.p0) / bins;
  y.ln_p0 = std::log(y.p0);
  y.ln_u = std::log(y.u);
  y.self = y.p0 * y.ln_p0 + bins * y.u * y.ln_u;
  return y;
}

// KL(x || y) and KL(y || x) for y an Unheard distribution, in O(1).
inline double KlToUnheard(const DistSums& x, const Unheard& y) {
  return x.nh * x.ln_nh + x.a - x.nh * y.ln_p0 - x.m * y.ln_u;
}
inline double KlFromUnheard(const Unheard& y, const DistSums& x) {
  return y.self - y.p0 * x.ln_nh - y.u * x.l;
}

// KL between Bernoulli distributions given their not-heard probabilities.
inline double KlBernoulli(double a, double b) {
  return a * std::log(a / b) + (1 - a) * std::log((1 - a) / (1 - b));
}

// A query's statistics for one AP the map knows.
struct QueryAp {
  uint32_t ap = 0;
  // KL: the smoothed distribution over the outcomes (not heard, then the
  // bins), its logarithm and sums.
  std::vector<float> p, lnp;
  DistSums sums;
  SmoothedSupport support;
  // kNN: mean RSSI over the window, not-heard scans at the floor value.
  double knn_mean_dbm = 0;
  // Horus: sums of the readings received, and of all scans with not-heard
  // ones at the floor value.
  double heard = 0, heard_s1 = 0, heard_s2 = 0;
  double all_s1 = 0, all_s2 = 0;
  // Sorensen: the mean powed value over the window's scans.
  double powed = 0;
};

// The mean over a site's (or window's) scans of the powed value
// max(0, rssi - min)^e, a scan that did not hear the AP giving 0, from the
// heard scans' mean and spread: a three-point Gauss-Hermite rule over a
// Gaussian of the readings, exact for one reading.
inline double MeanPowed(double heard,
                        double scans,
                        double mean_dbm,
                        double std_db,
                        double min_dbm,
                        double exponent) {
  auto f = [&](double r) {
    return r > min_dbm ? std::pow(r - min_dbm, exponent) : 0.0;
  };
  const double spread = std::sqrt(3.0) * std_db;
  const double e =
      std_db > 0
          ? (4 * f(mean_dbm) + f(mean_dbm + spread) + f(mean_dbm - spread)) / 6
          : f(mean_dbm);
  return heard / scans * e;
}

// A query's statistics for the APs the map knows, as every method needs
// them.
struct QueryData {
  std::vector<QueryAp> q;
  std::vector<int> slot_of_ap;  // Map AP index -> q slot, or -1.
  double n_q = 0;
  // The smoothing of the query's distributions (KL).
  SmoothingOptions smoothing;
  // KL: a site's AP heard below this (the device's floor) is no evidence.
  double site_floor_dbm = -std::numeric_limits<double>::infinity();
  double powed_sum = 0;  // Sorensen: sum of q's powed values.
};

inline constexpr double kSorensenLogWeightScale = 1 / 0.05;

}  // namespace internal

// A map compiled for the methods: per-site runs (CSR) of its AP entries with
// every method's per-entry values precomputed, the scan fingerprints' powed
// values, and the places (sites at one building, floor and position).
// Immutable once built; shared by every copy of a Localizer.
struct Localizer::Compiled {
  FingerprintMap map;
  LocalizerOptions options;
  int bins = 0;
  std::vector<uint32_t> site_begin;  // CSR over the sites' AP entries.
  std::vector<uint32_t> entry_ap;
  // KL, per entry: the sums of the smoothed distribution s, its floor
  // (SmoothedSupport), and over its support only (offset, first bin,
  // length into the packed arrays) s_b - floor_p and ln s_b - floor_ln_p;
  // elsewhere s is exactly its floor. Dot products with the query then
  // visit the site's support alone (see ScoreKl).
  std::vector<internal::DistSums> entry_sums;
  std::vector<SmoothedSupport> entry_support;
  std::vector<uint32_t> entry_offset;
  std::vector<float> support_dp, support_dlnp;
  std::vector<internal::Unheard> site_unheard;
  // kNN: mean RSSI with not-heard scans at the floor value.
  std::vector<double> entry_mean_dbm;
  // Horus, per entry: mean, 1 / (2 sigma^2) and ln sigma of the chosen
  // model.
  std::vector<double> entry_mu_dbm, entry_inv_2var, entry_ln_sigma;
  // Offsets: the mean RSSI of the scans that heard the AP, their share and
  // their spread.
  std::vector<float> entry_rssi_dbm, entry_heard_fraction, entry_std_db;
  // Sorensen: per entry the site's mean powed value, per site their sum.
  std::vector<float> entry_powed;
  std::vector<double> site_powed_sum;
  double powed_min_dbm = -100;
  // The weakest reading the map holds, dBm.
  double weakest_dbm = -150;
  // Sorensen over the scan fingerprints, when the map keeps them: CSR of
  // their readings' powed values, and per fingerprint their sum.
  std::vector<uint32_t> scan_begin, scan_entry_ap;
  std::vector<float> scan_entry_powed;
  std::vector<double> scan_powed_sum;
  // Places: sites at the same building, floor and position.
  std::vector<int> place_of_site;
  std::vector<Eigen::Vector2d> place_position;
  std::vector<std::optional<int>> place_building;
  std::vector<std::optional<int>> place_floor;
  bool several_levels = false;  // More than one (building, floor).

  // Localizer::Create's steps, in order (localizer.cc): the powed
  // representation's zero and the weakest reading, the scan fingerprints'
  // powed values, every site's entries, the places.
  void CompileFloors(const FingerprintMap& map);
  void CompileScans(const FingerprintMap& map);
  void CompileSites(const FingerprintMap& map);
  // One entry (AP `fp` of site `s`): every method's values; returns its
  // powed value. `p`, `lnp`: scratch of bins + 1 floats.
  double CompileEntry(const Site& s,
                      const ApFingerprint& fp,
                      double bin_width_db,
                      std::vector<float>& p,
                      std::vector<float>& lnp);
  void CompilePlaces(const FingerprintMap& map);

  // localizer_kl.cc.
  void ScoreKl(const internal::QueryData& qd,
               const std::vector<char>& skip,
               SiteScores& out) const;
  // The divergence over the bins of query AP `a` and entry `e`, both heard
  // (before its clamp to [0, cap]).
  double KlOfCommonAp(const internal::QueryAp& a,
                      uint32_t e,
                      bool q_to_s,
                      bool s_to_q) const;
  // localizer_baselines.cc.
  void ScoreKnn(const internal::QueryData& qd,
                const std::vector<char>& skip,
                SiteScores& out) const;
  void ScoreHorus(const internal::QueryData& qd,
                  const std::vector<char>& skip,
                  SiteScores& out) const;
  void ScoreSorensen(const internal::QueryData& qd,
                     const std::vector<char>& skip,
                     SiteScores& out) const;
  // The Sorensen distance of every scan fingerprint not skipped (+inf for
  // the rest).
  std::vector<double> SorensenOfScans(const internal::QueryData& qd,
                                      const std::vector<char>& skip) const;
  // Which scan fingerprints to skip: those of skipped sites, and of other
  // levels than `out` chose.
  std::vector<char> ScanSkip(const std::vector<char>& site_skip,
                             const SiteScores& out) const;
  void ScoreMethod(Method method,
                   const internal::QueryData& qd,
                   const std::vector<char>& skip,
                   SiteScores& out) const;
  // A query made ready for the methods: corrected, its per-AP statistics,
  // the sites skipped, the answer's counts.
  struct Prepared {
    internal::QueryData qd;
    std::vector<char> skip;
    SiteScores out;
  };
  // localizer_query.cc.
  StatusOr<Prepared> Prepare(const std::vector<WifiScan>& window,
                             Method method,
                             const LocateOptions& locate) const;
  // The window as the methods see it: corrected (the device's correction,
  // then its own offset when asked) and without the readings weaker than
  // the map holds; nullopt when that is `given` as it is.
  std::optional<std::vector<WifiScan>> Corrected(
      const std::vector<WifiScan>& given, const LocateOptions& locate) const;
  // One heard AP's statistics for every method (KL's distributions only
  // for kKl).
  internal::QueryAp QueryApOf(const ApFingerprint& fp,
                              double n_q,
                              const SmoothingOptions& smoothing,
                              Method method) const;
  // localizer_offset.cc.
  StatusOr<OffsetEstimate> EstimateOffsetOf(
      const std::vector<WifiScan>& window) const;
  // OffsetEstimate::likelihood of a query (its APs' statistics `heard` over
  // `scans` scans, its weakest reading `weakest_dbm`) over `sites`.
  OffsetLikelihood LikelihoodOf(const std::vector<ApFingerprint>& heard,
                                double scans,
                                double weakest_dbm,
                                const std::vector<int>& sites) const;
  // localizer_levels.cc.
  bool Hierarchical() const;
  // The level vote on the Sorensen evidence; returns the scan
  // fingerprints' distances when they voted.
  std::vector<double> DecideLevels(Prepared& p) const;
  // Skips the sites of other levels than `levels`.
  void KeepLevel(const LevelChoice& levels, Prepared& p) const;
  // Decides building, then floor, by the vote of the best items (sites or
  // scan fingerprints, `of_scans`) under `evidence` (lower is better), and
  // adds the sites of other levels to `site_skip`.
  void ChooseLevels(const std::vector<double>& evidence,
                    bool of_scans,
                    std::vector<char>& site_skip,
                    SiteScores& out) const;
};

}  // namespace rfs::fingerprint

#endif  // RFS_FINGERPRINT_INTERNAL_LOCALIZER_COMPILED_H_
