#include "fingerprint/tracker.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rfs::fingerprint {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

StatusOr<Tracker> Tracker::Create(Localizer localizer,
                                  const TrackerOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  return Tracker(std::move(localizer), options);
}

void Tracker::Reset() {
  log_belief_.clear();
  last_t_.reset();
}

StatusOr<Location> Tracker::Update(const std::vector<WifiScan>& window,
                                   const LocateOptions& locate) {
  if (window.empty()) return InvalidArgumentError("no scans", "scans");
  Time t = window.front().t;
  for (const WifiScan& s : window) t = std::max(t, s.t);
  if (last_t_ && t < *last_t_) {
    return InvalidArgumentError("window ends at " + FormatSeconds(t) +
                                    " s, before the previous one (" +
                                    FormatSeconds(*last_t_) + " s)",
                                "scans");
  }
  RFS_ASSIGN_OR_RETURN(SiteScores scores,
                       localizer_.Score(window, options_.method, locate));
  const std::vector<Site>& sites = localizer_.map().sites;
  const size_t n = sites.size();
  std::vector<double> log_post(n, -kInf);
  std::vector<double> evidence = scores.log_weight;
  for (double& v : evidence) v /= options_.temperature;
  if (log_belief_.empty()) {
    log_post = evidence;
  } else {
    // Predict: belief carried by the motion kernel, plus the reset share.
    const double dt = (t - *last_t_).seconds();
    const double sigma = options_.speed_mps * dt + options_.min_motion_m;
    const double inv_2s2 = 0.5 / (sigma * sigma);
    const double log_prune =
        std::log(std::max(options_.prune_fraction, 1e-300));
    std::vector<size_t> support;
    for (size_t i = 0; i < n; ++i) {
      if (log_belief_[i] >= log_prune) support.push_back(i);
    }
    std::vector<double> prior(n, 0.0);
    for (size_t j = 0; j < n; ++j) {
      double p = 0;
      for (size_t i : support) {
        if (sites[i].floor != sites[j].floor ||
            sites[i].building != sites[j].building)
          continue;
        const double d2 =
            (sites[i].position_m - sites[j].position_m).squaredNorm();
        p += std::exp(log_belief_[i] - d2 * inv_2s2);
      }
      prior[j] = p;
    }
    // Normalise the carried part, then mix in the reset share.
    double carried = 0;
    for (double p : prior) carried += p;
    for (size_t j = 0; j < n; ++j) {
      const double moved = carried > 0 ? prior[j] / carried : 0.0;
      const double p = (1 - options_.reset_fraction) * moved +
                       options_.reset_fraction / static_cast<double>(n);
      log_post[j] = std::log(p) + evidence[j];
    }
  }
  double top = -kInf;
  for (double v : log_post) top = std::max(top, v);
  if (!std::isfinite(top)) {
    return FailedPreconditionError("no site can explain the window", "scans");
  }
  for (double& v : log_post) v -= top;
  log_belief_ = log_post;
  last_t_ = t;
  SiteScores posterior = scores;
  posterior.log_weight = log_post;
  posterior.fingerprint_score.clear();  // The posterior is over sites.
  Location loc = localizer_.Estimate(posterior, options_.method);
  loc.scans = scores.scans;
  loc.aps_heard = scores.aps_heard;
  loc.aps_unknown = scores.aps_unknown;
  return loc;
}

}  // namespace rfs::fingerprint
