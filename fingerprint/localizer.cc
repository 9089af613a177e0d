#include "fingerprint/localizer.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <numeric>
#include <set>
#include <tuple>

namespace rfs::fingerprint {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Width of the KL dot products over a site's support (Eigen's packet of
// floats on SSE2, the baseline x86-64 vector unit).
constexpr int kLanes = 4;
using Lanes = Eigen::Array<float, kLanes, 1>;
Status Bad(const char* field, const std::string& message) {
  return InvalidArgumentError(message, field);
}

// A distribution's summary for the closed forms of the one-sided terms: its
// not-heard probability and sums over the heard bins.
struct DistSums {
  double nh = 0, ln_nh = 0;
  double a = 0;  // sum p ln p
  double m = 0;  // sum p
  double l = 0;  // sum ln p
};

DistSums Summarise(const float* p, const float* lnp, int bins) {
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

Unheard MakeUnheard(double scans, const SmoothingOptions& s, int bins) {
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
double KlToUnheard(const DistSums& x, const Unheard& y) {
  return x.nh * x.ln_nh + x.a - x.nh * y.ln_p0 - x.m * y.ln_u;
}
double KlFromUnheard(const Unheard& y, const DistSums& x) {
  return y.self - y.p0 * x.ln_nh - y.u * x.l;
}

// KL between Bernoulli distributions given their not-heard probabilities.
double KlBernoulli(double a, double b) {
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
double MeanPowed(double heard,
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

}  // namespace

std::string_view MethodName(Method method) {
  switch (method) {
    case Method::kKl:
      return "kl";
    case Method::kKnn:
      return "knn";
    case Method::kWeightedKnn:
      return "wknn";
    case Method::kHorus:
      return "horus";
    case Method::kSorensen:
      return "sorensen";
  }
  return "?";
}

StatusOr<Method> ParseMethod(std::string_view text) {
  for (Method m : AllMethods()) {
    if (text == MethodName(m)) return m;
  }
  return InvalidArgumentError("unknown method '" + std::string(text) +
                              "' (kl, knn, wknn, horus, sorensen)");
}

std::vector<Method> AllMethods() {
  return {Method::kKl,
          Method::kKnn,
          Method::kWeightedKnn,
          Method::kHorus,
          Method::kSorensen};
}

Status LocalizerOptions::Validate() const {
  Status s = kl.smoothing.Validate();
  if (!s.ok()) return InvalidArgumentError(s.message(), "kl." + s.context());
  if (kl.single_scan_smoothing) {
    s = kl.single_scan_smoothing->Validate();
    if (!s.ok()) {
      return InvalidArgumentError(
          s.message(),
          "kl.single_scan_smoothing." +
              s.context().substr(s.context().find('.') + 1));
    }
  }
  auto weight_ok = [](double w) { return w >= 0 && w <= 100; };
  if (!weight_ok(kl.query_only_weight))
    return Bad("kl.query_only_weight", "must be within [0, 100]");
  if (!weight_ok(kl.site_only_weight))
    return Bad("kl.site_only_weight", "must be within [0, 100]");
  if (!(kl.max_ap_divergence >= 0) || !std::isfinite(kl.max_ap_divergence))
    return Bad("kl.max_ap_divergence", "must be 0 (none) or positive");
  if (!(kl.site_only_cap >= 0) || !std::isfinite(kl.site_only_cap))
    return Bad("kl.site_only_cap", "must be 0 (none) or positive");
  if (!(kl.kernel_sigma > 0) || !std::isfinite(kl.kernel_sigma))
    return Bad("kl.kernel_sigma", "must be positive");
  if (kl.k < 1 || kl.k > 1000) return Bad("kl.k", "must be within [1, 1000]");
  if (knn.k < 1 || knn.k > 1000)
    return Bad("knn.k", "must be within [1, 1000]");
  if (!(knn.not_heard_rssi_dbm >= -200 && knn.not_heard_rssi_dbm <= 0))
    return Bad("knn.not_heard_rssi_dbm", "must be within [-200, 0] dBm");
  if (!(horus.min_std_db >= 0.1 && horus.min_std_db <= 50))
    return Bad("horus.min_std_db", "must be within [0.1, 50] dB");
  if (!(horus.unheard_density_per_db > 0 && horus.unheard_density_per_db < 1))
    return Bad("horus.unheard_density_per_db", "must be within (0, 1)");
  if (!(horus.not_heard_rssi_dbm >= -200 && horus.not_heard_rssi_dbm <= 0))
    return Bad("horus.not_heard_rssi_dbm", "must be within [-200, 0] dBm");
  if (horus.k < 1 || horus.k > 1000)
    return Bad("horus.k", "must be within [1, 1000]");
  if (sorensen.k < 1 || sorensen.k > 1000)
    return Bad("sorensen.k", "must be within [1, 1000]");
  if (sorensen.min_rssi_dbm &&
      !(*sorensen.min_rssi_dbm >= -200 && *sorensen.min_rssi_dbm <= -20))
    return Bad("sorensen.min_rssi_dbm", "must be within [-200, -20] dBm");
  if (!(sorensen.exponent >= 0.1 && sorensen.exponent <= 10))
    return Bad("sorensen.exponent", "must be within [0.1, 10]");
  if (!(offset.max_offset_db >= 0 && offset.max_offset_db <= 60))
    return Bad("offset.max_offset_db", "must be within [0, 60] dB");
  if (!(offset.miss_penalty_db >= 0 && offset.miss_penalty_db <= 100))
    return Bad("offset.miss_penalty_db", "must be within [0, 100] dB");
  if (offset.min_common_aps < 1 || offset.min_common_aps > 1000)
    return Bad("offset.min_common_aps", "must be within [1, 1000]");
  if (!(offset.min_heard_fraction >= 0 && offset.min_heard_fraction <= 1))
    return Bad("offset.min_heard_fraction", "must be within [0, 1]");
  if (!(offset.threshold_margin_db >= 0 && offset.threshold_margin_db <= 50))
    return Bad("offset.threshold_margin_db", "must be within [0, 50] dB");
  if (offset.likelihood_sites < 1 || offset.likelihood_sites > 1000)
    return Bad("offset.likelihood_sites", "must be within [1, 1000]");
  if (!(offset.min_gain > 0 && offset.min_gain <= 1 && offset.max_gain >= 1 &&
        offset.max_gain <= 10))
    return Bad("offset.min_gain", "need 0 < min_gain <= 1 <= max_gain <= 10");
  if (!(offset.gain_step > 0 &&
        (offset.max_gain - offset.min_gain) / offset.gain_step <= 200))
    return Bad("offset.gain_step",
               "must be positive, at most 200 steps from min_gain to max_gain");
  if (!(offset.extra_std_db > 0 && offset.extra_std_db <= 20))
    return Bad("offset.extra_std_db", "must be within (0, 20] dB");
  if (!(offset.unheard_density_per_db > 0 && offset.unheard_density_per_db < 1))
    return Bad("offset.unheard_density_per_db", "must be within (0, 1)");
  if (levels.vote_sites < 1 || levels.vote_sites > 1000)
    return Bad("levels.vote_sites", "must be within [1, 1000]");
  if (top_matches < 0 || top_matches > 1000)
    return Bad("top_matches", "must be within [0, 1000]");
  return Status::Ok();
}

namespace {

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

constexpr double kSorensenLogWeightScale = 1 / 0.05;

}  // namespace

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
  std::vector<DistSums> entry_sums;
  std::vector<SmoothedSupport> entry_support;
  std::vector<uint32_t> entry_offset;
  std::vector<float> support_dp, support_dlnp;
  std::vector<Unheard> site_unheard;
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

  void ScoreKl(const QueryData& qd,
               const std::vector<char>& skip,
               SiteScores& out) const;
  void ScoreKnn(const QueryData& qd,
                const std::vector<char>& skip,
                SiteScores& out) const;
  void ScoreHorus(const QueryData& qd,
                  const std::vector<char>& skip,
                  SiteScores& out) const;
  void ScoreSorensen(const QueryData& qd,
                     const std::vector<char>& skip,
                     SiteScores& out) const;
  // The Sorensen distance of every scan fingerprint not skipped (+inf for
  // the rest).
  std::vector<double> SorensenOfScans(const QueryData& qd,
                                      const std::vector<char>& skip) const;
  // Which scan fingerprints to skip: those of skipped sites, and of other
  // levels than `out` chose.
  std::vector<char> ScanSkip(const std::vector<char>& site_skip,
                             const SiteScores& out) const;
  void ScoreMethod(Method method,
                   const QueryData& qd,
                   const std::vector<char>& skip,
                   SiteScores& out) const;
  // A query made ready for the methods: corrected, its per-AP statistics,
  // the sites skipped, the answer's counts.
  struct Prepared {
    QueryData qd;
    std::vector<char> skip;
    SiteScores out;
  };
  StatusOr<Prepared> Prepare(const std::vector<WifiScan>& window,
                             Method method,
                             const LocateOptions& locate) const;
  StatusOr<OffsetEstimate> EstimateOffsetOf(
      const std::vector<WifiScan>& window) const;
  // OffsetEstimate::likelihood of a query (its APs' statistics `heard` over
  // `scans` scans, its weakest reading `weakest_dbm`) over `sites`.
  OffsetLikelihood LikelihoodOf(const std::vector<ApFingerprint>& heard,
                                double scans,
                                double weakest_dbm,
                                const std::vector<int>& sites) const;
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

StatusOr<Localizer> Localizer::Create(FingerprintMap map,
                                      const LocalizerOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  Status valid = map.Validate();
  if (!valid.ok()) return valid.WithContext("fingerprint map");
  auto c = std::make_shared<Compiled>();
  c->options = options;
  c->bins = map.histogram.bins();
  size_t entries = 0;
  for (const Site& s : map.sites) entries += s.aps.size();
  c->site_begin.reserve(map.sites.size() + 1);
  c->entry_ap.reserve(entries);
  c->entry_sums.reserve(entries);
  c->entry_support.reserve(entries);
  c->entry_offset.reserve(entries);
  c->entry_mean_dbm.reserve(entries);
  c->entry_mu_dbm.reserve(entries);
  c->entry_inv_2var.reserve(entries);
  c->entry_ln_sigma.reserve(entries);
  c->entry_powed.reserve(entries);
  const SmoothingOptions& sm = options.kl.smoothing;
  const HorusOptions& horus = options.horus;
  // The powed representation's zero: the lowest reading the map holds
  // (its means less the Gauss-Hermite spread) minus 1 dB.
  if (options.sorensen.min_rssi_dbm) {
    c->powed_min_dbm = *options.sorensen.min_rssi_dbm;
  } else {
    double lowest = kInf;
    for (const Site& s : map.sites) {
      for (const ApFingerprint& fp : s.aps) {
        lowest = std::min(lowest,
                          fp.mean_rssi_dbm - std::sqrt(3.0) * fp.std_rssi_db);
      }
    }
    for (const ScanFingerprint& f : map.scans) {
      for (const ScanFingerprint::Reading& r : f.readings)
        lowest = std::min(lowest, static_cast<double>(r.rssi_dbm));
    }
    c->powed_min_dbm = std::isfinite(lowest) ? lowest - 1 : -100;
  }
  {
    double lowest = kInf;
    for (const Site& s : map.sites) {
      for (const ApFingerprint& fp : s.aps)
        lowest = std::min(lowest, fp.mean_rssi_dbm);
    }
    for (const ScanFingerprint& f : map.scans) {
      for (const ScanFingerprint::Reading& r : f.readings)
        lowest = std::min(lowest, static_cast<double>(r.rssi_dbm));
    }
    if (std::isfinite(lowest)) c->weakest_dbm = lowest;
  }
  for (const ScanFingerprint& f : map.scans) {
    c->scan_begin.push_back(static_cast<uint32_t>(c->scan_entry_ap.size()));
    double sum = 0;
    for (const ScanFingerprint::Reading& r : f.readings) {
      const double powed = MeanPowed(
          1, 1, r.rssi_dbm, 0, c->powed_min_dbm, options.sorensen.exponent);
      c->scan_entry_ap.push_back(r.ap);
      c->scan_entry_powed.push_back(static_cast<float>(powed));
      sum += powed;
    }
    c->scan_powed_sum.push_back(sum);
  }
  c->scan_begin.push_back(static_cast<uint32_t>(c->scan_entry_ap.size()));
  std::vector<float> p(static_cast<size_t>(c->bins) + 1);
  std::vector<float> lnp(p.size());
  size_t e = 0;
  for (const Site& s : map.sites) {
    c->site_begin.push_back(static_cast<uint32_t>(e));
    c->site_unheard.push_back(MakeUnheard(s.scans, sm, c->bins));
    double powed_sum = 0;
    for (const ApFingerprint& fp : s.aps) {
      c->entry_ap.push_back(fp.ap);
      const SmoothedSupport support = SmoothedDistribution(
          fp.snr_counts, fp.heard, s.scans, sm, map.histogram.bin_width_db, p);
      for (size_t o = 0; o < p.size(); ++o) lnp[o] = std::log(p[o]);
      c->entry_sums.push_back(Summarise(p.data(), lnp.data(), c->bins));
      c->entry_support.push_back(support);
      c->entry_offset.push_back(static_cast<uint32_t>(c->support_dp.size()));
      for (int b = support.first_bin; b >= 0 && b <= support.last_bin; ++b) {
        c->support_dp.push_back(p[b + 1] - support.floor_p);
        c->support_dlnp.push_back(lnp[b + 1] - support.floor_ln_p);
      }
      // Zeros up to a multiple of kLanes, so that the dot products in
      // ScoreKl run whole SIMD lanes (a zero times the query's finite value
      // adds 0).
      while (c->support_dp.size() % kLanes != 0) {
        c->support_dp.push_back(0.0f);
        c->support_dlnp.push_back(0.0f);
      }
      c->entry_mean_dbm.push_back(
          RssiWithNotHeard(&fp, s.scans, options.knn.not_heard_rssi_dbm)
              .mean_dbm);
      double mu = fp.mean_rssi_dbm, sigma = fp.std_rssi_db;
      if (horus.model == HorusModel::kNotHeardAsValue) {
        const RssiMoments m =
            RssiWithNotHeard(&fp, s.scans, horus.not_heard_rssi_dbm);
        mu = m.mean_dbm;
        sigma = std::sqrt(m.variance_db2);
      }
      sigma = std::max(horus.min_std_db, sigma);
      c->entry_mu_dbm.push_back(mu);
      c->entry_rssi_dbm.push_back(static_cast<float>(fp.mean_rssi_dbm));
      c->entry_heard_fraction.push_back(static_cast<float>(fp.heard / s.scans));
      c->entry_std_db.push_back(static_cast<float>(fp.std_rssi_db));
      c->entry_inv_2var.push_back(0.5 / (sigma * sigma));
      c->entry_ln_sigma.push_back(std::log(sigma));
      const double powed = MeanPowed(fp.heard,
                                     s.scans,
                                     fp.mean_rssi_dbm,
                                     fp.std_rssi_db,
                                     c->powed_min_dbm,
                                     options.sorensen.exponent);
      c->entry_powed.push_back(static_cast<float>(powed));
      powed_sum += powed;
      ++e;
    }
    c->site_powed_sum.push_back(powed_sum);
  }
  c->site_begin.push_back(static_cast<uint32_t>(e));
  using PlaceKey =
      std::tuple<std::optional<int>, std::optional<int>, double, double>;
  std::map<PlaceKey, int> place_index;
  std::set<std::pair<std::optional<int>, std::optional<int>>> levels;
  for (const Site& s : map.sites) {
    const PlaceKey key{s.building, s.floor, s.position_m.x(), s.position_m.y()};
    auto [it, inserted] =
        place_index.insert({key, static_cast<int>(c->place_position.size())});
    if (inserted) {
      c->place_position.push_back(s.position_m);
      c->place_building.push_back(s.building);
      c->place_floor.push_back(s.floor);
    }
    c->place_of_site.push_back(it->second);
    levels.insert({s.building, s.floor});
  }
  c->several_levels = levels.size() > 1;
  c->map = std::move(map);
  return Localizer(std::move(c));
}

const FingerprintMap& Localizer::map() const { return c_->map; }
const LocalizerOptions& Localizer::options() const { return c_->options; }

void Localizer::Compiled::ScoreKl(const QueryData& qd,
                                  const std::vector<char>& skip,
                                  SiteScores& out) const {
  // D(site) = sum over the union of the site's and the query's APs of the
  // per-AP divergence; an AP only one side heard is compared with the
  // other side's never-heard distribution.
  const std::vector<QueryAp>& q = qd.q;
  const KlOptions& kl = options.kl;
  const double cap = kl.max_ap_divergence > 0 ? kl.max_ap_divergence : kInf;
  const double site_only_cap =
      kl.site_only_cap > 0 ? std::min(kl.site_only_cap, cap) : cap;
  const Unheard q0 = MakeUnheard(qd.n_q, qd.smoothing, bins);
  const bool sym = kl.divergence == Divergence::kSymmetric;
  const bool q_to_s = sym || kl.divergence == Divergence::kQueryToSite;
  const bool s_to_q = sym || kl.divergence == Divergence::kSiteToQuery;
  const bool ignore = kl.one_sided == OneSidedAps::kIgnore;
  const bool presence = kl.one_sided == OneSidedAps::kPresenceOnly;
  // An AP the query heard and the site did not.
  auto query_only = [&](const QueryAp& a, const Unheard& s0) {
    double d = 0;
    if (presence) {
      if (q_to_s) d += KlBernoulli(a.sums.nh, s0.p0);
      if (s_to_q) d += KlBernoulli(s0.p0, a.sums.nh);
    } else {
      if (q_to_s) d += KlToUnheard(a.sums, s0);
      if (s_to_q) d += KlFromUnheard(s0, a.sums);
    }
    return kl.query_only_weight * std::min(d, cap);
  };
  // Each query AP's query-only term depends on the site only through its
  // scan count, which sites often share: the terms and their sum are kept
  // for the first 16 counts met (a site's AP heard by both sides takes its
  // term back out of the sum).
  struct QueryOnlyTerms {
    double scans = 0;
    double total = 0;
    std::vector<double> per_ap;
  };
  std::vector<QueryOnlyTerms> query_only_terms;
  auto terms_for = [&](double n_s, const Unheard& s0) -> const QueryOnlyTerms* {
    for (const QueryOnlyTerms& t : query_only_terms) {
      if (t.scans == n_s) return &t;
    }
    if (query_only_terms.size() == 16) return nullptr;
    QueryOnlyTerms& t = query_only_terms.emplace_back();
    t.scans = n_s;
    t.per_ap.reserve(q.size());
    for (const QueryAp& a : q) {
      t.per_ap.push_back(query_only(a, s0));
      t.total += t.per_ap.back();
    }
    return &t;
  };
  const size_t sites = map.sites.size();
  for (size_t s = 0; s < sites; ++s) {
    if (skip[s]) continue;
    const Unheard& s0 = site_unheard[s];
    const QueryOnlyTerms* terms =
        ignore ? nullptr : terms_for(map.sites[s].scans, s0);
    double d_total = 0;
    double common_query_only = 0;
    int common = 0;
    for (uint32_t e = site_begin[s]; e < site_begin[s + 1]; ++e) {
      const int slot = qd.slot_of_ap[entry_ap[e]];
      if (slot >= 0) {
        const QueryAp& a = q[static_cast<size_t>(slot)];
        // Over the bins, with the site's support S and floor f:
        //   sum q ln s = sum_S q (ln s - ln f) + ln f * sum q
        //   sum s ln q = sum_S (s - f) ln q + f * sum ln q.
        const DistSums& x = entry_sums[e];
        const SmoothedSupport& sup = entry_support[e];
        const float* dp = support_dp.data() + entry_offset[e];
        const float* dl = support_dlnp.data() + entry_offset[e];
        const float* qp = a.p.data() + 1 + sup.first_bin;
        const float* ql = a.lnp.data() + 1 + sup.first_bin;
        const int n = sup.last_bin - sup.first_bin + 1;
        Lanes acc_q_ln_s = Lanes::Zero(), acc_s_ln_q = Lanes::Zero();
        for (int b = 0; b < n; b += kLanes) {
          acc_q_ln_s +=
              Eigen::Map<const Lanes>(qp + b) * Eigen::Map<const Lanes>(dl + b);
          acc_s_ln_q +=
              Eigen::Map<const Lanes>(dp + b) * Eigen::Map<const Lanes>(ql + b);
        }
        const float q_ln_s = acc_q_ln_s.sum();
        const float s_ln_q = acc_s_ln_q.sum();
        double d = 0;
        if (q_to_s) {
          d += a.sums.nh * (a.sums.ln_nh - x.ln_nh) + a.sums.a -
               (q_ln_s + sup.floor_ln_p * a.sums.m);
        }
        if (s_to_q) {
          d += x.nh * (x.ln_nh - a.sums.ln_nh) + x.a -
               (s_ln_q + sup.floor_p * a.sums.l);
        }
        // Float rounding can leave a hair below 0 for equal inputs.
        d_total += std::min(std::max(d, 0.0), cap);
        ++common;
        if (!ignore) {
          common_query_only += terms != nullptr
                                   ? terms->per_ap[static_cast<size_t>(slot)]
                                   : query_only(a, s0);
        }
      } else if (!ignore && entry_rssi_dbm[e] >= qd.site_floor_dbm) {
        const DistSums& x = entry_sums[e];
        double d = 0;
        if (presence) {
          if (q_to_s) d += KlBernoulli(q0.p0, x.nh);
          if (s_to_q) d += KlBernoulli(x.nh, q0.p0);
        } else {
          if (q_to_s) d += KlFromUnheard(q0, x);
          if (s_to_q) d += KlToUnheard(x, q0);
        }
        d_total += kl.site_only_weight * std::min(d, site_only_cap);
      }
    }
    if (ignore) {
      d_total = common > 0 ? d_total / common : kInf;
    } else {
      double all = 0;
      if (terms != nullptr) {
        all = terms->total;
      } else {
        for (const QueryAp& a : q) all += query_only(a, s0);
      }
      d_total += all - common_query_only;
    }
    out.score[s] = d_total;
    out.log_weight[s] = -d_total / kl.kernel_sigma;
  }
}

void Localizer::Compiled::ScoreKnn(const QueryData& qd,
                                   const std::vector<char>& skip,
                                   SiteScores& out) const {
  // d^2 = sum over every AP of the map of (query mean - site mean)^2,
  // not-heard at v0 on both sides; APs neither heard add 0, so only the
  // site's and the query's APs are visited.
  const double v0 = options.knn.not_heard_rssi_dbm;
  double base = 0;
  for (const QueryAp& a : qd.q)
    base += (a.knn_mean_dbm - v0) * (a.knn_mean_dbm - v0);
  for (size_t s = 0; s < map.sites.size(); ++s) {
    if (skip[s]) continue;
    double d2 = base;
    for (uint32_t e = site_begin[s]; e < site_begin[s + 1]; ++e) {
      const int slot = qd.slot_of_ap[entry_ap[e]];
      const double qv =
          slot >= 0 ? qd.q[static_cast<size_t>(slot)].knn_mean_dbm : v0;
      const double m = entry_mean_dbm[e];
      d2 += (qv - m) * (qv - m) - (qv - v0) * (qv - v0);
    }
    const double d = std::sqrt(std::max(0.0, d2));
    out.score[s] = d;
    out.log_weight[s] = -d * d / 32.0;
  }
}

void Localizer::Compiled::ScoreHorus(const QueryData& qd,
                                     const std::vector<char>& skip,
                                     SiteScores& out) const {
  const HorusOptions& h = options.horus;
  const double half_ln_2pi = 0.5 * std::log(2 * std::numbers::pi);
  const size_t sites = map.sites.size();
  const double n_q = qd.n_q;
  if (h.model == HorusModel::kHeardOnly) {
    // log P(readings | site) = sum over the query's readings of ln N(r; mu,
    // sigma), or ln(unheard density) for an AP the site never heard.
    const double ln_eps = std::log(h.unheard_density_per_db);
    double base = 0;
    for (const QueryAp& a : qd.q) base += a.heard * ln_eps;
    for (size_t s = 0; s < sites; ++s) {
      if (skip[s]) continue;
      double ll = base;
      for (uint32_t e = site_begin[s]; e < site_begin[s + 1]; ++e) {
        const int slot = qd.slot_of_ap[entry_ap[e]];
        if (slot < 0) continue;
        const QueryAp& a = qd.q[static_cast<size_t>(slot)];
        const double mu = entry_mu_dbm[e];
        const double sq =
            std::max(0.0, a.heard_s2 - 2 * mu * a.heard_s1 + a.heard * mu * mu);
        ll += -a.heard * (entry_ln_sigma[e] + half_ln_2pi) -
              sq * entry_inv_2var[e] - a.heard * ln_eps;
      }
      out.score[s] = -ll;
      out.log_weight[s] = ll;
    }
    return;
  }
  // Every AP of the map, not-heard scans at v0 on both sides; each term is
  // taken relative to what a site that never heard the AP (mu = v0, sigma =
  // min_std_db) gives, so APs neither heard add 0.
  const double v0 = h.not_heard_rssi_dbm;
  const double ln_min = std::log(h.min_std_db);
  const double inv_2var_min = 0.5 / (h.min_std_db * h.min_std_db);
  for (size_t s = 0; s < sites; ++s) {
    if (skip[s]) continue;
    double ll = 0;
    for (uint32_t e = site_begin[s]; e < site_begin[s + 1]; ++e) {
      const int slot = qd.slot_of_ap[entry_ap[e]];
      double s1 = n_q * v0, s2 = n_q * v0 * v0;
      if (slot >= 0) {
        s1 = qd.q[static_cast<size_t>(slot)].all_s1;
        s2 = qd.q[static_cast<size_t>(slot)].all_s2;
      }
      const double mu = entry_mu_dbm[e];
      const double term =
          -n_q * entry_ln_sigma[e] -
          std::max(0.0, s2 - 2 * mu * s1 + n_q * mu * mu) * entry_inv_2var[e];
      const double unheard_term =
          -n_q * ln_min -
          std::max(0.0, s2 - 2 * v0 * s1 + n_q * v0 * v0) * inv_2var_min;
      ll += term - unheard_term;
    }
    out.score[s] = -ll;
    out.log_weight[s] = ll;
  }
}

void Localizer::Compiled::ScoreSorensen(const QueryData& qd,
                                        const std::vector<char>& skip,
                                        SiteScores& out) const {
  // sum |p - q| over every AP = sum p + sum q - 2 sum min(p, q), the last
  // over the APs both heard: one pass over the site's entries.
  for (size_t s = 0; s < map.sites.size(); ++s) {
    if (skip[s]) continue;
    double common = 0;
    for (uint32_t e = site_begin[s]; e < site_begin[s + 1]; ++e) {
      const int slot = qd.slot_of_ap[entry_ap[e]];
      if (slot < 0) continue;
      common += std::min(static_cast<double>(entry_powed[e]),
                         qd.q[static_cast<size_t>(slot)].powed);
    }
    const double total = site_powed_sum[s] + qd.powed_sum;
    const double d = total > 0 ? std::max(0.0, 1 - 2 * common / total) : 1.0;
    out.score[s] = d;
    out.log_weight[s] = -d * kSorensenLogWeightScale;
  }
}

std::vector<double> Localizer::Compiled::SorensenOfScans(
    const QueryData& qd, const std::vector<char>& skip) const {
  std::vector<double> d(map.scans.size(), kInf);
  for (size_t i = 0; i < map.scans.size(); ++i) {
    if (skip[i]) continue;
    double common = 0;
    for (uint32_t e = scan_begin[i]; e < scan_begin[i + 1]; ++e) {
      const int slot = qd.slot_of_ap[scan_entry_ap[e]];
      if (slot < 0) continue;
      common += std::min(static_cast<double>(scan_entry_powed[e]),
                         qd.q[static_cast<size_t>(slot)].powed);
    }
    const double total = scan_powed_sum[i] + qd.powed_sum;
    d[i] = total > 0 ? std::max(0.0, 1 - 2 * common / total) : 1.0;
  }
  return d;
}

std::vector<char> Localizer::Compiled::ScanSkip(
    const std::vector<char>& site_skip, const SiteScores& out) const {
  std::vector<char> skip(map.scans.size(), 0);
  for (size_t i = 0; i < map.scans.size(); ++i) {
    const ScanFingerprint& f = map.scans[i];
    if (f.site >= 0) {
      skip[i] = site_skip[static_cast<size_t>(f.site)];
    } else if (out.levels_chosen) {
      skip[i] = f.building != out.building || f.floor != out.floor;
    }
  }
  return skip;
}

void Localizer::Compiled::ScoreMethod(Method method,
                                      const QueryData& qd,
                                      const std::vector<char>& skip,
                                      SiteScores& out) const {
  switch (method) {
    case Method::kKl:
      return ScoreKl(qd, skip, out);
    case Method::kKnn:
    case Method::kWeightedKnn:
      return ScoreKnn(qd, skip, out);
    case Method::kHorus:
      return ScoreHorus(qd, skip, out);
    case Method::kSorensen:
      return ScoreSorensen(qd, skip, out);
  }
}

void Localizer::Compiled::ChooseLevels(const std::vector<double>& evidence,
                                       bool of_scans,
                                       std::vector<char>& site_skip,
                                       SiteScores& out) const {
  const size_t items = of_scans ? map.scans.size() : map.sites.size();
  auto building_of = [&](size_t i) {
    return of_scans ? map.scans[i].building : map.sites[i].building;
  };
  auto floor_of = [&](size_t i) {
    return of_scans ? map.scans[i].floor : map.sites[i].floor;
  };
  std::vector<char> live(items, 0);
  for (size_t i = 0; i < items; ++i) live[i] = std::isfinite(evidence[i]);
  const int voters = options.levels.vote_sites;
  // One vote per item among the `voters` best still live; the level with
  // most votes wins, a tie going to the level of the better item. Items of
  // other levels are then no longer live.
  auto vote = [&](auto level_of) -> std::pair<std::optional<int>, double> {
    std::vector<size_t> order;
    std::set<std::optional<int>> distinct;
    for (size_t i = 0; i < items; ++i) {
      if (!live[i]) continue;
      order.push_back(i);
      distinct.insert(level_of(i));
    }
    if (distinct.size() <= 1) {
      return {distinct.empty() ? std::nullopt : *distinct.begin(), 1.0};
    }
    const size_t n = std::min(order.size(), static_cast<size_t>(voters));
    std::partial_sort(order.begin(),
                      order.begin() + static_cast<long>(n),
                      order.end(),
                      [&](size_t a, size_t b) {
                        if (evidence[a] != evidence[b])
                          return evidence[a] < evidence[b];
                        return a < b;
                      });
    // Per level: votes, and the rank of its best item.
    std::map<std::optional<int>, std::pair<int, size_t>> count;
    for (size_t i = 0; i < n; ++i) {
      auto [it, inserted] = count.insert({level_of(order[i]), {0, i}});
      ++it->second.first;
    }
    auto best = count.begin();
    for (auto it = count.begin(); it != count.end(); ++it) {
      if (it->second.first > best->second.first ||
          (it->second.first == best->second.first &&
           it->second.second < best->second.second))
        best = it;
    }
    for (size_t i = 0; i < items; ++i) {
      if (level_of(i) != best->first) live[i] = 0;
    }
    return {best->first, static_cast<double>(best->second.first) / n};
  };
  std::tie(out.building, out.building_confidence) = vote(building_of);
  std::tie(out.floor, out.floor_confidence) = vote(floor_of);
  out.levels_chosen = true;
  for (size_t s = 0; s < map.sites.size(); ++s) {
    if (map.sites[s].building != out.building ||
        map.sites[s].floor != out.floor)
      site_skip[s] = 1;
  }
}

std::vector<WifiScan> LevelCorrection::Apply(
    const std::vector<WifiScan>& window) const {
  std::vector<WifiScan> out = window;
  for (WifiScan& scan : out) {
    for (WifiReading& r : scan.readings) {
      r.rssi_dbm = std::clamp(
          std::round((r.rssi_dbm + 60 - offset_db) / gain - 60), -150.0, 0.0);
    }
  }
  return out;
}

StatusOr<Localizer::Compiled::Prepared> Localizer::Compiled::Prepare(
    const std::vector<WifiScan>& given,
    Method method,
    const LocateOptions& locate) const {
  const Compiled& c = *this;
  const LocalizerOptions& o = c.options;
  RFS_RETURN_IF_ERROR(ValidateScans(given, "scans"));
  if (given.empty()) return InvalidArgumentError("no scans", "scans");
  size_t readings = 0;
  for (const WifiScan& s : given) readings += s.readings.size();
  if (readings == 0)
    return InvalidArgumentError("the window has no readings", "scans");
  // Readings weaker than the map's weakest (with a dB for rounding) say
  // nothing the map can place; copied only when there is one to drop.
  const double weakest = c.weakest_dbm - 1;
  bool too_weak = false;
  for (const WifiScan& s : given) {
    for (const WifiReading& r : s.readings) too_weak |= r.rssi_dbm < weakest;
  }
  std::vector<WifiScan> corrected;
  const bool copy = locate.correction || locate.align_offset || too_weak;
  if (copy) {
    corrected = locate.correction ? locate.correction->Apply(given) : given;
    if (locate.align_offset) {
      const StatusOr<OffsetEstimate> own = EstimateOffsetOf(corrected);
      if (own.ok()) {
        corrected = LevelCorrection{own->offset_db, 1.0}.Apply(corrected);
      }
    }
    for (WifiScan& s : corrected) {
      std::erase_if(s.readings,
                    [&](const WifiReading& r) { return r.rssi_dbm < weakest; });
    }
  }
  const std::vector<WifiScan>& window = copy ? corrected : given;
  const size_t sites = map.sites.size();
  Prepared p;
  p.skip.assign(sites, 0);
  for (size_t i = 0; i < locate.excluded_sites.size(); ++i) {
    const int s = locate.excluded_sites[i];
    if (s < 0 || s >= static_cast<int>(sites))
      return InvalidArgumentError("site index out of range",
                                  "excluded_sites[" + std::to_string(i) + "]");
    p.skip[static_cast<size_t>(s)] = 1;
  }

  // The query's per-AP statistics, accumulated as a site's are.
  SiteScores& out = p.out;
  out.scans = static_cast<int>(window.size());
  SiteAccumulator acc(map.histogram);
  std::vector<Bssid> unknown;
  std::vector<int> aps;
  for (const WifiScan& scan : window) {
    aps.resize(scan.readings.size());
    for (size_t i = 0; i < scan.readings.size(); ++i) {
      aps[i] = map.FindAccessPoint(scan.readings[i].bssid);
      if (aps[i] < 0) unknown.push_back(scan.readings[i].bssid);
    }
    acc.AddScan(scan, aps);
  }
  std::sort(unknown.begin(), unknown.end());
  out.aps_unknown = static_cast<int>(
      std::unique(unknown.begin(), unknown.end()) - unknown.begin());
  const std::vector<ApFingerprint> heard = acc.Finish();
  out.aps_heard = static_cast<int>(heard.size());
  if (heard.empty()) {
    return FailedPreconditionError(
        "none of the " + std::to_string(out.aps_unknown) +
            " access points heard is in the fingerprint map",
        "scans");
  }
  int live = 0;
  for (size_t s = 0; s < sites; ++s) live += p.skip[s] ? 0 : 1;
  if (live == 0)
    return FailedPreconditionError("every site is excluded", "excluded_sites");

  QueryData& qd = p.qd;
  qd.n_q = acc.scans();
  if (locate.correction && locate.correction->floor_dbm)
    qd.site_floor_dbm = *locate.correction->floor_dbm;
  qd.smoothing = qd.n_q == 1 && o.kl.single_scan_smoothing
                     ? *o.kl.single_scan_smoothing
                     : o.kl.smoothing;
  qd.q.resize(heard.size());
  qd.slot_of_ap.assign(map.access_points.size(), -1);
  for (size_t i = 0; i < heard.size(); ++i) {
    const ApFingerprint& fp = heard[i];
    QueryAp& a = qd.q[i];
    a.ap = fp.ap;
    qd.slot_of_ap[fp.ap] = static_cast<int>(i);
    if (method == Method::kKl) {
      // kLanes - 1 zeros past the last bin: a padded support ending there
      // reads them (see Create).
      a.p.assign(static_cast<size_t>(c.bins) + kLanes, 0.0f);
      a.lnp.assign(a.p.size(), 0.0f);
      a.support =
          SmoothedDistribution(fp.snr_counts,
                               fp.heard,
                               qd.n_q,
                               qd.smoothing,
                               map.histogram.bin_width_db,
                               std::span<float>(a.p.data(), c.bins + 1));
      // Outside its support a distribution is its floor: one log for all
      // of those bins (the same float std::log gives for each).
      a.lnp[0] = std::log(a.p[0]);
      for (int b = 1; b <= c.bins; ++b) {
        const int bin = b - 1;
        a.lnp[b] = bin >= a.support.first_bin && bin <= a.support.last_bin
                       ? std::log(a.p[b])
                       : a.support.floor_ln_p;
      }
      a.sums = Summarise(a.p.data(), a.lnp.data(), c.bins);
    }
    a.knn_mean_dbm =
        RssiWithNotHeard(&fp, qd.n_q, o.knn.not_heard_rssi_dbm).mean_dbm;
    a.heard = fp.heard;
    a.heard_s1 = fp.heard * fp.mean_rssi_dbm;
    a.heard_s2 = fp.heard * (fp.std_rssi_db * fp.std_rssi_db +
                             fp.mean_rssi_dbm * fp.mean_rssi_dbm);
    const double v0 = o.horus.not_heard_rssi_dbm;
    a.all_s1 = a.heard_s1 + (qd.n_q - fp.heard) * v0;
    a.all_s2 = a.heard_s2 + (qd.n_q - fp.heard) * v0 * v0;
    a.powed = MeanPowed(fp.heard,
                        qd.n_q,
                        fp.mean_rssi_dbm,
                        fp.std_rssi_db,
                        c.powed_min_dbm,
                        o.sorensen.exponent);
    qd.powed_sum += a.powed;
  }
  out.score.assign(sites, kInf);
  out.log_weight.assign(sites, -kInf);
  return p;
}

std::vector<double> Localizer::Compiled::DecideLevels(Prepared& p) const {
  // The Sorensen evidence: of the scan fingerprints, or of the sites.
  if (!map.scans.empty() && options.levels.vote_scans) {
    std::vector<double> d = SorensenOfScans(p.qd, ScanSkip(p.skip, p.out));
    ChooseLevels(d, true, p.skip, p.out);
    return d;
  }
  SiteScores evidence;
  evidence.score.assign(map.sites.size(), kInf);
  evidence.log_weight.assign(map.sites.size(), -kInf);
  ScoreSorensen(p.qd, p.skip, evidence);
  ChooseLevels(evidence.score, false, p.skip, p.out);
  return {};
}

void Localizer::Compiled::KeepLevel(const LevelChoice& levels,
                                    Prepared& p) const {
  SiteScores& out = p.out;
  out.levels_chosen = true;
  out.building = levels.building;
  out.floor = levels.floor;
  out.building_confidence = levels.building_confidence;
  out.floor_confidence = levels.floor_confidence;
  for (size_t s = 0; s < map.sites.size(); ++s) {
    if (map.sites[s].building != out.building ||
        map.sites[s].floor != out.floor)
      p.skip[s] = 1;
  }
}

bool Localizer::Compiled::Hierarchical() const {
  return several_levels &&
         options.levels.selection == LevelSelection::kHierarchical;
}

StatusOr<SiteScores> Localizer::Score(const std::vector<WifiScan>& given,
                                      Method method,
                                      const LocateOptions& locate) const {
  const Compiled& c = *c_;
  RFS_ASSIGN_OR_RETURN(Compiled::Prepared p, c.Prepare(given, method, locate));
  SiteScores& out = p.out;
  const bool scans = !c.map.scans.empty();
  // Building and floor first, from their own evidence; the method then
  // compares the query with that floor's sites only.
  std::vector<double> scan_evidence;
  bool scored = false;
  if (c.Hierarchical()) {
    if (locate.levels) {
      c.KeepLevel(*locate.levels, p);
    } else if (c.options.levels.evidence == LevelEvidence::kMethod) {
      c.ScoreMethod(method, p.qd, p.skip, out);
      c.ChooseLevels(out.score, false, p.skip, out);
      for (size_t s = 0; s < c.map.sites.size(); ++s) {
        if (!p.skip[s]) continue;
        out.score[s] = kInf;
        out.log_weight[s] = -kInf;
      }
      scored = true;
    } else {
      scan_evidence = c.DecideLevels(p);
    }
  }
  if (!scored) c.ScoreMethod(method, p.qd, p.skip, out);
  // Sorensen's estimate compares the query with every scan fingerprint
  // (the level vote's distances when it has them).
  if (method == Method::kSorensen && scans) {
    const std::vector<char> skip = c.ScanSkip(p.skip, out);
    if (scan_evidence.empty()) {
      out.fingerprint_score = c.SorensenOfScans(p.qd, skip);
    } else {
      out.fingerprint_score = std::move(scan_evidence);
      for (size_t i = 0; i < skip.size(); ++i) {
        if (skip[i]) out.fingerprint_score[i] = kInf;
      }
    }
  }
  return out;
}

StatusOr<LevelChoice> Localizer::ChooseLevels(
    const std::vector<WifiScan>& window, const LocateOptions& locate) const {
  const Compiled& c = *c_;
  LevelChoice choice;
  if (!c.Hierarchical() || c.options.levels.evidence == LevelEvidence::kMethod)
    return choice;
  RFS_ASSIGN_OR_RETURN(Compiled::Prepared p,
                       c.Prepare(window, Method::kSorensen, locate));
  c.DecideLevels(p);
  choice.decided = true;
  choice.building = p.out.building;
  choice.floor = p.out.floor;
  choice.building_confidence = p.out.building_confidence;
  choice.floor_confidence = p.out.floor_confidence;
  return choice;
}

Location Localizer::Estimate(const SiteScores& scores, Method method) const {
  const Compiled& c = *c_;
  const LocalizerOptions& o = c.options;
  const std::vector<Site>& sites = c.map.sites;
  const std::vector<double>& log_weight = scores.log_weight;
  const std::vector<double>& score = scores.score;
  Location loc;
  loc.method = method;
  int k = o.kl.k;
  if (method == Method::kKnn || method == Method::kWeightedKnn) k = o.knn.k;
  if (method == Method::kHorus) k = o.horus.k;
  if (method == Method::kSorensen) k = o.sorensen.k;
  const bool kernel = method == Method::kKl || method == Method::kHorus;
  // Sorensen counts fingerprints (scans when the map keeps them, else
  // sites), as its paper does; the others count places.
  const bool by_scan =
      method == Method::kSorensen && !scores.fingerprint_score.empty();
  const bool by_site = method == Method::kSorensen && !by_scan;

  double top = -kInf;
  for (double lw : log_weight) top = std::max(top, lw);
  if (!std::isfinite(top)) return loc;
  const std::vector<ScanFingerprint>& scans = c.map.scans;
  const size_t units = by_scan   ? scans.size()
                       : by_site ? sites.size()
                                 : c.place_position.size();
  auto unit_of = [&](size_t s) {
    return by_site ? static_cast<int>(s) : c.place_of_site[s];
  };
  auto unit_building = [&](int u) {
    return by_scan ? scans[u].building
                   : (by_site ? sites[u].building : c.place_building[u]);
  };
  auto unit_floor = [&](int u) {
    return by_scan ? scans[u].floor
                   : (by_site ? sites[u].floor : c.place_floor[u]);
  };
  auto unit_position = [&](int u) -> const Eigen::Vector2d& {
    return by_scan ? scans[u].position_m
                   : (by_site ? sites[u].position_m : c.place_position[u]);
  };
  // Per unit: the kernel weight of its sites (a mixture over a place's
  // passages) and its best site (the nearest-neighbour methods rank by
  // it); a scan fingerprint is its own best.
  std::vector<double> unit_weight(units, 0.0);
  std::vector<int> unit_best(units, -1);
  if (by_scan) {
    for (size_t u = 0; u < units; ++u) {
      if (std::isfinite(scores.fingerprint_score[u]))
        unit_best[u] = static_cast<int>(u);
    }
  } else {
    for (size_t s = 0; s < sites.size(); ++s) {
      if (!std::isfinite(log_weight[s])) continue;
      const int u = unit_of(s);
      if (kernel) unit_weight[u] += std::exp(log_weight[s] - top);
      if (unit_best[u] < 0 || log_weight[s] > log_weight[unit_best[u]])
        unit_best[u] = static_cast<int>(s);
    }
  }
  std::vector<int> order;
  for (size_t u = 0; u < units; ++u) {
    if (unit_best[u] >= 0) order.push_back(static_cast<int>(u));
  }
  auto rank = [&](int u) {
    if (by_scan) return -scores.fingerprint_score[u];
    return kernel ? unit_weight[u] : log_weight[unit_best[u]];
  };
  auto better = [&](int a, int b) {
    if (rank(a) != rank(b)) return rank(a) > rank(b);
    return a < b;
  };
  size_t best_k = std::min(order.size(), static_cast<size_t>(k));
  if (by_site || by_scan) {
    // Ties with the k-th neighbour are neighbours too (the paper's rule).
    std::sort(order.begin(), order.end(), better);
    while (best_k < order.size() &&
           std::abs(rank(order[best_k]) - rank(order[best_k - 1])) < 1e-12)
      ++best_k;
  } else {
    std::partial_sort(order.begin(),
                      order.begin() + static_cast<long>(best_k),
                      order.end(),
                      better);
  }
  order.resize(best_k);
  std::vector<double> w(best_k);
  for (size_t i = 0; i < best_k; ++i) {
    const int u = order[i];
    switch (method) {
      case Method::kKnn:
      case Method::kSorensen:
        w[i] = 1.0;
        break;
      case Method::kWeightedKnn:
        w[i] = 1.0 / std::max(score[unit_best[u]], 1e-3);
        break;
      default:
        w[i] = unit_weight[u];
    }
  }
  // The building with the most weight, then the floor with the most weight
  // in it (a tie goes to the better unit's); the estimate on that floor.
  auto most = [&](auto level_of, auto in_scope) {
    std::map<std::optional<int>, std::pair<double, size_t>> weight;
    double scope = 0;
    for (size_t i = 0; i < best_k; ++i) {
      if (!in_scope(order[i])) continue;
      auto [it, inserted] = weight.insert({level_of(order[i]), {0.0, i}});
      it->second.first += w[i];
      scope += w[i];
    }
    auto best = weight.begin();
    for (auto it = weight.begin(); it != weight.end(); ++it) {
      if (it->second.first > best->second.first + 1e-12 ||
          (std::abs(it->second.first - best->second.first) <= 1e-12 &&
           it->second.second < best->second.second))
        best = it;
    }
    return std::make_pair(best->first,
                          scope > 0 ? best->second.first / scope : 1.0);
  };
  const auto [building, building_share] =
      most(unit_building, [](int) { return true; });
  const auto [floor, floor_share] =
      most(unit_floor, [&](int u) { return unit_building(u) == building; });
  auto on_level = [&](int u) {
    return unit_building(u) == building && unit_floor(u) == floor;
  };
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  double total = 0;
  for (size_t i = 0; i < best_k; ++i) {
    if (!on_level(order[i])) continue;
    sum += w[i] * unit_position(order[i]);
    total += w[i];
  }
  loc.position_m = sum / total;
  loc.building = building;
  loc.floor = floor;
  if (scores.levels_chosen) {
    loc.building_confidence = scores.building_confidence;
    loc.floor_confidence = scores.floor_confidence;
  } else {
    loc.building_confidence = building_share;
    loc.floor_confidence = floor_share;
  }
  double spread = 0;
  std::vector<double> share(units, 0.0);  // Of the estimate, per unit.
  for (size_t i = 0; i < best_k; ++i) {
    if (!on_level(order[i])) continue;
    spread += w[i] * (unit_position(order[i]) - loc.position_m).squaredNorm();
    share[order[i]] = w[i] / total;
  }
  loc.uncertainty_m = std::sqrt(spread / total);

  // The best sites, each with its part of its unit's share.
  std::vector<int> best_sites;
  for (size_t s = 0; s < sites.size(); ++s) {
    if (std::isfinite(log_weight[s])) best_sites.push_back(static_cast<int>(s));
  }
  const size_t shown =
      std::min(best_sites.size(), static_cast<size_t>(o.top_matches));
  std::partial_sort(best_sites.begin(),
                    best_sites.begin() + static_cast<long>(shown),
                    best_sites.end(),
                    [&](int a, int b) {
                      if (log_weight[a] != log_weight[b])
                        return log_weight[a] > log_weight[b];
                      return a < b;
                    });
  for (size_t i = 0; i < shown; ++i) {
    const int s = best_sites[i];
    const int u = by_scan ? -1 : unit_of(static_cast<size_t>(s));
    Match m;
    m.site = s;
    m.position_m = sites[s].position_m;
    m.building = sites[s].building;
    m.floor = sites[s].floor;
    m.score = score[s];
    if (by_scan) {
      // The share of the estimate's fingerprints that the site's scans
      // are.
      for (size_t j = 0; j < best_k; ++j) {
        if (scans[order[j]].site == s) m.weight += share[order[j]];
      }
    } else if (kernel) {
      m.weight = unit_weight[u] > 0
                     ? share[u] * std::exp(log_weight[s] - top) / unit_weight[u]
                     : 0.0;
    } else {
      m.weight = unit_best[u] == s ? share[u] : 0.0;
    }
    loc.top_matches.push_back(m);
  }
  return loc;
}

StatusOr<OffsetEstimate> Localizer::EstimateOffset(
    const std::vector<WifiScan>& window) const {
  return c_->EstimateOffsetOf(window);
}

StatusOr<OffsetEstimate> Localizer::Compiled::EstimateOffsetOf(
    const std::vector<WifiScan>& window) const {
  const Compiled& c = *this;
  const FingerprintMap& map = c.map;
  const OffsetOptions& o = c.options.offset;
  if (window.empty()) return InvalidArgumentError("no scans", "scans");
  RFS_RETURN_IF_ERROR(ValidateScans(window, "scans"));
  // The query's mean RSSI per AP the map knows, and its weakest reading.
  SiteAccumulator acc(map.histogram);
  std::vector<int> aps;
  double weakest_reading = kInf;
  for (const WifiScan& scan : window) {
    aps.resize(scan.readings.size());
    for (size_t i = 0; i < scan.readings.size(); ++i) {
      aps[i] = map.FindAccessPoint(scan.readings[i].bssid);
      weakest_reading = std::min(weakest_reading, scan.readings[i].rssi_dbm);
    }
    acc.AddScan(scan, aps);
  }
  const std::vector<ApFingerprint> heard = acc.Finish();
  std::vector<double> q(map.access_points.size(), kInf);
  // Whether an AP was heard in every scan of the window (one a phone's
  // threshold hides at times is censored: only its high draws were heard).
  std::vector<char> steady(map.access_points.size(), 0);
  double weakest = kInf;
  for (const ApFingerprint& fp : heard) {
    q[fp.ap] = fp.mean_rssi_dbm;
    steady[fp.ap] = fp.heard >= acc.scans();
    weakest = std::min(weakest, fp.mean_rssi_dbm - fp.std_rssi_db);
  }
  const double p2 = o.miss_penalty_db * o.miss_penalty_db;
  OffsetEstimate best;
  best.cost_db2 = kInf;
  std::vector<float> site_only;
  std::vector<std::pair<double, int>> ranked;  // (cost, site)
  // Readings near the query's weakest are censored (a phone's threshold
  // keeps only the high draws there): they count as heard, but their
  // levels are left out of the offset.
  const double censored_below = weakest + o.threshold_margin_db;
  for (size_t s = 0; s < map.sites.size(); ++s) {
    double sum = 0, sum2 = 0;
    int common = 0, levelled = 0;
    for (uint32_t e = c.site_begin[s]; e < c.site_begin[s + 1]; ++e) {
      const double v = q[c.entry_ap[e]];
      if (!std::isfinite(v)) continue;
      ++common;
      if (v < censored_below || !steady[c.entry_ap[e]]) continue;
      const double d = v - c.entry_rssi_dbm[e];
      sum += d;
      sum2 += d * d;
      ++levelled;
    }
    if (levelled < o.min_common_aps) continue;
    const double delta =
        std::clamp(sum / levelled, -o.max_offset_db, o.max_offset_db);
    // Misses: the query's APs the site never heard, and the site's strong
    // ones the query did not (above the query's threshold after delta).
    const int query_only = static_cast<int>(heard.size()) - common;
    site_only.clear();
    for (uint32_t e = c.site_begin[s]; e < c.site_begin[s + 1]; ++e) {
      if (std::isfinite(q[c.entry_ap[e]])) continue;
      if (c.entry_heard_fraction[e] >= o.min_heard_fraction)
        site_only.push_back(c.entry_rssi_dbm[e]);
    }
    const double level = weakest + o.threshold_margin_db - delta;
    const int misses =
        query_only + static_cast<int>(std::count_if(
                         site_only.begin(), site_only.end(), [&](float r) {
                           return r >= level;
                         }));
    const double spread =
        sum2 - 2 * delta * sum + levelled * delta * delta;  // sum (d - delta)^2
    const double cost =
        (std::max(0.0, spread) + p2 * misses) / (levelled + misses);
    ranked.push_back({cost, static_cast<int>(s)});
    if (cost < best.cost_db2) {
      best.cost_db2 = cost;
      best.offset_db = delta;
      best.site = static_cast<int>(s);
      best.common_aps = common;
    }
  }
  if (best.site < 0) {
    return FailedPreconditionError("no site shares " +
                                       std::to_string(o.min_common_aps) +
                                       " access points with the query",
                                   "scans");
  }
  for (uint32_t e = c.site_begin[best.site]; e < c.site_begin[best.site + 1];
       ++e) {
    const double v = q[c.entry_ap[e]];
    if (std::isfinite(v) && v >= censored_below && steady[c.entry_ap[e]])
      best.pairs.push_back({c.entry_rssi_dbm[e], v});
  }
  const size_t m =
      std::min(ranked.size(), static_cast<size_t>(o.likelihood_sites));
  std::partial_sort(ranked.begin(), ranked.begin() + m, ranked.end());
  std::vector<int> sites;
  for (size_t i = 0; i < m; ++i) sites.push_back(ranked[i].second);
  best.likelihood = LikelihoodOf(heard, acc.scans(), weakest_reading, sites);
  return best;
}

namespace {

// The standard normal CDF, tabulated (the likelihood grid evaluates it for
// every site AP and cell).
double NormalCdf(double z) {
  constexpr double kRange = 8, kPerUnit = 32;
  constexpr int kSize = static_cast<int>(2 * kRange * kPerUnit) + 1;
  static const std::vector<double> table = [] {
    std::vector<double> t(kSize);
    for (int i = 0; i < kSize; ++i)
      t[i] = 0.5 * std::erfc(-(i / kPerUnit - kRange) / std::numbers::sqrt2);
    return t;
  }();
  const double x = (std::clamp(z, -kRange, kRange) + kRange) * kPerUnit;
  const int i = std::min(static_cast<int>(x), kSize - 2);
  const double w = x - i;
  return table[i] + w * (table[i + 1] - table[i]);
}

}  // namespace

bool OffsetLikelihood::SameGrid(const OffsetLikelihood& other) const {
  return first_offset_db == other.first_offset_db &&
         offset_step_db == other.offset_step_db && offsets == other.offsets &&
         first_gain == other.first_gain && gain_step == other.gain_step &&
         gains == other.gains;
}

OffsetLikelihood Localizer::Compiled::LikelihoodOf(
    const std::vector<ApFingerprint>& heard,
    double scans,
    double weakest_dbm,
    const std::vector<int>& sites) const {
  const Compiled& c = *this;
  const OffsetOptions& o = c.options.offset;
  OffsetLikelihood out;
  const int grid = static_cast<int>(std::floor(o.max_offset_db));
  out.first_offset_db = -grid;
  out.offset_step_db = 1;
  out.offsets = 2 * grid + 1;
  out.first_gain = o.min_gain;
  out.gain_step = o.gain_step;
  out.gains = static_cast<int>(
                  std::floor((o.max_gain - o.min_gain) / o.gain_step + 1e-9)) +
              1;
  const size_t cells = static_cast<size_t>(out.offsets) * out.gains;
  // In levels + 60 dB (the gain's pivot): the query's per-AP sums.
  struct Ap {
    double h = 0, s1 = 0, s2 = 0, mean = 0;
  };
  std::vector<int> slot(c.map.access_points.size(), -1);
  std::vector<Ap> qa(heard.size());
  double heard_readings = 0;
  for (size_t i = 0; i < heard.size(); ++i) {
    const ApFingerprint& fp = heard[i];
    slot[fp.ap] = static_cast<int>(i);
    const double u = fp.mean_rssi_dbm + 60;
    qa[i] = {fp.heard,
             fp.heard * u,
             fp.heard * (fp.std_rssi_db * fp.std_rssi_db + u * u),
             u};
    heard_readings += fp.heard;
  }
  // Per cell: 1 / gain, and the censoring level in the scanner's levels
  // (+60): the device's threshold or the map's weakest level, the higher.
  std::vector<double> inv_g(cells), censor(cells), offset(cells);
  for (int j = 0; j < out.gains; ++j) {
    const double g = out.first_gain + j * out.gain_step;
    for (int i = 0; i < out.offsets; ++i) {
      const size_t k = static_cast<size_t>(j) * out.offsets + i;
      offset[k] = out.first_offset_db + i * out.offset_step_db;
      inv_g[k] = 1 / g;
      censor[k] = std::max((weakest_dbm - 0.5 + 60 - offset[k]) / g,
                           c.weakest_dbm - 0.5 + 60);
    }
  }
  const double half_ln_2pi = 0.5 * std::log(2 * std::numbers::pi);
  std::vector<double> mix(cells, -kInf), ll(cells);
  for (const int s : sites) {
    // The query's APs the site never heard: the unheard density.
    double query_only = heard_readings;
    for (uint32_t e = c.site_begin[s]; e < c.site_begin[s + 1]; ++e) {
      const int q = slot[c.entry_ap[e]];
      if (q >= 0) query_only -= qa[q].h;
    }
    for (size_t k = 0; k < cells; ++k)
      ll[k] = query_only *
              (std::log(o.unheard_density_per_db) + std::log(inv_g[k]));
    for (uint32_t e = c.site_begin[s]; e < c.site_begin[s + 1]; ++e) {
      const double f = std::clamp<double>(c.entry_heard_fraction[e], 0, 1);
      const double mu = c.entry_rssi_dbm[e] + 60;
      const double sd = c.entry_std_db[e];
      const double var = sd * sd + o.extra_std_db * o.extra_std_db;
      const double inv_sigma = 1 / std::sqrt(var);
      const int qi = slot[c.entry_ap[e]];
      // The probability that a scan of the device did not hear the AP.
      auto ln_missed = [&](size_t k) {
        return std::log(std::max(
            1e-9, (1 - f) + f * NormalCdf((censor[k] - mu) * inv_sigma)));
      };
      if (qi < 0) {
        for (size_t k = 0; k < cells; ++k) ll[k] += scans * ln_missed(k);
        continue;
      }
      const Ap& a = qa[qi];
      const double ln_heard =
          std::log(std::max(f, 1e-9)) + std::log(inv_sigma) - half_ln_2pi;
      for (size_t k = 0; k < cells; ++k) {
        // sum over the heard scans of ((u - offset) / g - mu)^2.
        const double d1 = a.s1 - a.h * offset[k];
        const double d2 =
            a.s2 - 2 * offset[k] * a.s1 + a.h * offset[k] * offset[k];
        const double sq =
            d2 * inv_g[k] * inv_g[k] - 2 * mu * d1 * inv_g[k] + a.h * mu * mu;
        ll[k] += a.h * (ln_heard + std::log(inv_g[k])) -
                 0.5 * std::max(0.0, sq) * inv_sigma * inv_sigma;
        if (scans > a.h) ll[k] += (scans - a.h) * ln_missed(k);
      }
    }
    for (size_t k = 0; k < cells; ++k) {
      const double hi = std::max(mix[k], ll[k]);
      mix[k] = hi + std::log(std::exp(mix[k] - hi) + std::exp(ll[k] - hi));
    }
  }
  out.per_scan.resize(cells);
  const double ln_m = std::log(static_cast<double>(sites.size()));
  for (size_t k = 0; k < cells; ++k)
    out.per_scan[k] = (mix[k] - ln_m) / std::max(1.0, scans);
  return out;
}

StatusOr<Location> Localizer::Locate(const std::vector<WifiScan>& window,
                                     Method method,
                                     const LocateOptions& locate) const {
  RFS_ASSIGN_OR_RETURN(SiteScores scores, Score(window, method, locate));
  Location loc = Estimate(scores, method);
  loc.scans = scores.scans;
  loc.aps_heard = scores.aps_heard;
  loc.aps_unknown = scores.aps_unknown;
  return loc;
}

}  // namespace rfs::fingerprint
