// The localiser's baselines: kNN on mean RSSI (RADAR), the Gaussian
// likelihood (Horus) and the Sorensen distance of powed RSSI, scoring every
// site (and, for Sorensen, every scan fingerprint) against a query.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "fingerprint/internal/localizer_compiled.h"

namespace rfs::fingerprint {

using internal::kInf;
using internal::kSorensenLogWeightScale;
using internal::QueryAp;
using internal::QueryData;

namespace {

// The Sorensen distance of a fingerprint (entries [begin, end) of `ap` and
// `powed`, whose powed values sum to `sum`) and the query: sum |p - q| /
// sum (p + q), where sum |p - q| over every AP = sum p + sum q - 2 sum
// min(p, q), the last over the APs both heard.
double SorensenOf(uint32_t begin,
                  uint32_t end,
                  const std::vector<uint32_t>& ap,
                  const std::vector<float>& powed,
                  double sum,
                  const QueryData& qd) {
  double common = 0;
  for (uint32_t e = begin; e < end; ++e) {
    const int slot = qd.slot_of_ap[ap[e]];
    if (slot < 0) continue;
    common += std::min(static_cast<double>(powed[e]),
                       qd.q[static_cast<size_t>(slot)].powed);
  }
  const double total = sum + qd.powed_sum;
  return total > 0 ? std::max(0.0, 1 - 2 * common / total) : 1.0;
}

}  // namespace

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
  // One pass over the site's entries (SorensenOf).
  for (size_t s = 0; s < map.sites.size(); ++s) {
    if (skip[s]) continue;
    const double d = SorensenOf(site_begin[s],
                                site_begin[s + 1],
                                entry_ap,
                                entry_powed,
                                site_powed_sum[s],
                                qd);
    out.score[s] = d;
    out.log_weight[s] = -d * kSorensenLogWeightScale;
  }
}

std::vector<double> Localizer::Compiled::SorensenOfScans(
    const QueryData& qd, const std::vector<char>& skip) const {
  std::vector<double> d(map.scans.size(), kInf);
  for (size_t i = 0; i < map.scans.size(); ++i) {
    if (skip[i]) continue;
    d[i] = SorensenOf(scan_begin[i],
                      scan_begin[i + 1],
                      scan_entry_ap,
                      scan_entry_powed,
                      scan_powed_sum[i],
                      qd);
  }
  return d;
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

}  // namespace rfs::fingerprint
