// The KL-divergence kernel regression's site scores (Mirowski et al., IPIN
// 2011): per AP the divergence between the query's and the site's smoothed
// SNR distributions, summed over the APs either side heard, and the kernel
// exp(-D / sigma) as the site's weight.
#include <algorithm>
#include <cmath>
#include <vector>

#include "fingerprint/internal/localizer_compiled.h"

namespace rfs::fingerprint {

using internal::DistSums;
using internal::kInf;
using internal::kLanes;
using internal::KlBernoulli;
using internal::KlFromUnheard;
using internal::KlToUnheard;
using internal::Lanes;
using internal::MakeUnheard;
using internal::QueryAp;
using internal::QueryData;
using internal::Unheard;

namespace {

// The divergence of an AP one side heard (`heard`) and the other did not
// (`unheard`, its never-heard distribution): KL(heard || unheard) when
// `heard_to_unheard`, plus KL(unheard || heard) when `unheard_to_heard`;
// over the not-heard outcome alone with `presence`.
double OneSidedKl(const DistSums& heard,
                  const Unheard& unheard,
                  bool heard_to_unheard,
                  bool unheard_to_heard,
                  bool presence) {
  double d = 0;
  if (presence) {
    if (heard_to_unheard) d += KlBernoulli(heard.nh, unheard.p0);
    if (unheard_to_heard) d += KlBernoulli(unheard.p0, heard.nh);
  } else {
    if (heard_to_unheard) d += KlToUnheard(heard, unheard);
    if (unheard_to_heard) d += KlFromUnheard(unheard, heard);
  }
  return d;
}

}  // namespace

double Localizer::Compiled::KlOfCommonAp(const QueryAp& a,
                                         uint32_t e,
                                         bool q_to_s,
                                         bool s_to_q) const {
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
  return d;
}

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
    return kl.query_only_weight *
           std::min(OneSidedKl(a.sums, s0, q_to_s, s_to_q, presence), cap);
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
        const double d = KlOfCommonAp(a, e, q_to_s, s_to_q);
        // Float rounding can leave a hair below 0 for equal inputs.
        d_total += std::min(std::max(d, 0.0), cap);
        ++common;
        if (!ignore) {
          common_query_only += terms != nullptr
                                   ? terms->per_ap[static_cast<size_t>(slot)]
                                   : query_only(a, s0);
        }
      } else if (!ignore && entry_rssi_dbm[e] >= qd.site_floor_dbm) {
        // The site heard it, the query did not.
        const double d =
            OneSidedKl(entry_sums[e], q0, s_to_q, q_to_s, presence);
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

}  // namespace rfs::fingerprint
