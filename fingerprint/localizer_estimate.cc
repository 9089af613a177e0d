// The estimate from the sites' scores: the k best units (places, sites or
// scan fingerprints), their building and floor by weight, the weighted mean
// position on that floor with its spread, and the best sites with their
// share of it.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <utility>
#include <vector>

#include "fingerprint/internal/localizer_compiled.h"

namespace rfs::fingerprint {

using internal::kInf;

namespace {

// What an estimate ranks and averages: places (sites at one building,
// floor and position; the kernel methods and kNN), sites (Sorensen
// without scan fingerprints) or scan fingerprints (Sorensen with them).
struct Units {
  bool by_scan = false;
  bool by_site = false;
  const std::vector<Site>* sites = nullptr;
  const std::vector<ScanFingerprint>* scans = nullptr;
  const std::vector<int>* place_of_site = nullptr;
  const std::vector<Eigen::Vector2d>* place_position = nullptr;
  const std::vector<std::optional<int>>* place_building = nullptr;
  const std::vector<std::optional<int>>* place_floor = nullptr;

  size_t count() const {
    return by_scan   ? scans->size()
           : by_site ? sites->size()
                     : place_position->size();
  }
  // The unit of site `s` (not for scan fingerprints).
  int of(size_t s) const {
    return by_site ? static_cast<int>(s) : (*place_of_site)[s];
  }
  std::optional<int> building(int u) const {
    return by_scan ? (*scans)[u].building
                   : (by_site ? (*sites)[u].building : (*place_building)[u]);
  }
  std::optional<int> floor(int u) const {
    return by_scan ? (*scans)[u].floor
                   : (by_site ? (*sites)[u].floor : (*place_floor)[u]);
  }
  const Eigen::Vector2d& position(int u) const {
    return by_scan ? (*scans)[u].position_m
                   : (by_site ? (*sites)[u].position_m : (*place_position)[u]);
  }
};

// Per unit: the kernel weight of its sites (a mixture over a place's
// passages) and its best site (the nearest-neighbour methods rank by it);
// a scan fingerprint is its own best.
struct UnitScores {
  std::vector<double> weight;
  std::vector<int> best;
};

UnitScores ScoreUnits(const Units& units,
                      const SiteScores& scores,
                      bool kernel,
                      double top) {
  const std::vector<double>& log_weight = scores.log_weight;
  UnitScores us;
  us.weight.assign(units.count(), 0.0);
  us.best.assign(units.count(), -1);
  if (units.by_scan) {
    for (size_t u = 0; u < units.count(); ++u) {
      if (std::isfinite(scores.fingerprint_score[u]))
        us.best[u] = static_cast<int>(u);
    }
    return us;
  }
  for (size_t s = 0; s < units.sites->size(); ++s) {
    if (!std::isfinite(log_weight[s])) continue;
    const int u = units.of(s);
    if (kernel) us.weight[u] += std::exp(log_weight[s] - top);
    if (us.best[u] < 0 || log_weight[s] > log_weight[us.best[u]])
      us.best[u] = static_cast<int>(s);
  }
  return us;
}

// The units of the estimate, best first, and their weights.
struct Neighbours {
  std::vector<int> order;
  std::vector<double> w;
};

Neighbours Nearest(const Units& units,
                   const UnitScores& us,
                   const SiteScores& scores,
                   Method method,
                   bool kernel,
                   int k) {
  const std::vector<double>& log_weight = scores.log_weight;
  Neighbours n;
  std::vector<int>& order = n.order;
  for (size_t u = 0; u < units.count(); ++u) {
    if (us.best[u] >= 0) order.push_back(static_cast<int>(u));
  }
  auto rank = [&](int u) {
    if (units.by_scan) return -scores.fingerprint_score[u];
    return kernel ? us.weight[u] : log_weight[us.best[u]];
  };
  auto better = [&](int a, int b) {
    if (rank(a) != rank(b)) return rank(a) > rank(b);
    return a < b;
  };
  size_t best_k = std::min(order.size(), static_cast<size_t>(k));
  if (units.by_site || units.by_scan) {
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
  n.w.resize(best_k);
  for (size_t i = 0; i < best_k; ++i) {
    const int u = order[i];
    switch (method) {
      case Method::kKnn:
      case Method::kSorensen:
        n.w[i] = 1.0;
        break;
      case Method::kWeightedKnn:
        n.w[i] = 1.0 / std::max(scores.score[us.best[u]], 1e-3);
        break;
      default:
        n.w[i] = us.weight[u];
    }
  }
  return n;
}

// The level (`level_of` a unit) with the most weight among the neighbours
// `in_scope` (a tie goes to the better unit's), and its share of it.
template <typename LevelOf, typename InScope>
std::pair<std::optional<int>, double> MostWeight(const Neighbours& n,
                                                 LevelOf level_of,
                                                 InScope in_scope) {
  std::map<std::optional<int>, std::pair<double, size_t>> weight;
  double scope = 0;
  for (size_t i = 0; i < n.order.size(); ++i) {
    if (!in_scope(n.order[i])) continue;
    auto [it, inserted] = weight.insert({level_of(n.order[i]), {0.0, i}});
    it->second.first += n.w[i];
    scope += n.w[i];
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
}

// The building with the most weight, then the floor with the most weight
// in it; the weighted mean position on that floor and its spread. Returns
// each unit's share of the estimate.
std::vector<double> PlaceOnLevel(const Units& units,
                                 const Neighbours& n,
                                 const SiteScores& scores,
                                 Location& loc) {
  const auto [building, building_share] = MostWeight(
      n, [&](int u) { return units.building(u); }, [](int) { return true; });
  const auto [floor, floor_share] = MostWeight(
      n,
      [&](int u) { return units.floor(u); },
      [&](int u) { return units.building(u) == building; });
  auto on_level = [&](int u) {
    return units.building(u) == building && units.floor(u) == floor;
  };
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  double total = 0;
  for (size_t i = 0; i < n.order.size(); ++i) {
    if (!on_level(n.order[i])) continue;
    sum += n.w[i] * units.position(n.order[i]);
    total += n.w[i];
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
  std::vector<double> share(units.count(), 0.0);
  for (size_t i = 0; i < n.order.size(); ++i) {
    if (!on_level(n.order[i])) continue;
    spread +=
        n.w[i] * (units.position(n.order[i]) - loc.position_m).squaredNorm();
    share[n.order[i]] = n.w[i] / total;
  }
  loc.uncertainty_m = std::sqrt(spread / total);
  return share;
}

// The `shown` best sites, each with its part of its unit's share.
void AddTopMatches(const Units& units,
                   const UnitScores& us,
                   const Neighbours& n,
                   const std::vector<double>& share,
                   const SiteScores& scores,
                   bool kernel,
                   double top,
                   int top_matches,
                   Location& loc) {
  const std::vector<Site>& sites = *units.sites;
  const std::vector<double>& log_weight = scores.log_weight;
  std::vector<int> best_sites;
  for (size_t s = 0; s < sites.size(); ++s) {
    if (std::isfinite(log_weight[s])) best_sites.push_back(static_cast<int>(s));
  }
  const size_t shown =
      std::min(best_sites.size(), static_cast<size_t>(top_matches));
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
    const int u = units.by_scan ? -1 : units.of(static_cast<size_t>(s));
    Match m;
    m.site = s;
    m.position_m = sites[s].position_m;
    m.building = sites[s].building;
    m.floor = sites[s].floor;
    m.score = scores.score[s];
    if (units.by_scan) {
      // The share of the estimate's fingerprints that the site's scans
      // are.
      for (size_t j = 0; j < n.order.size(); ++j) {
        if ((*units.scans)[n.order[j]].site == s) m.weight += share[n.order[j]];
      }
    } else if (kernel) {
      m.weight = us.weight[u] > 0
                     ? share[u] * std::exp(log_weight[s] - top) / us.weight[u]
                     : 0.0;
    } else {
      m.weight = us.best[u] == s ? share[u] : 0.0;
    }
    loc.top_matches.push_back(m);
  }
}

}  // namespace

Location Localizer::Estimate(const SiteScores& scores, Method method) const {
  const Compiled& c = *c_;
  const LocalizerOptions& o = c.options;
  Location loc;
  loc.method = method;
  int k = o.kl.k;
  if (method == Method::kKnn || method == Method::kWeightedKnn) k = o.knn.k;
  if (method == Method::kHorus) k = o.horus.k;
  if (method == Method::kSorensen) k = o.sorensen.k;
  const bool kernel = method == Method::kKl || method == Method::kHorus;
  // Sorensen counts fingerprints (scans when the map keeps them, else
  // sites), as its paper does; the others count places.
  Units units;
  units.by_scan =
      method == Method::kSorensen && !scores.fingerprint_score.empty();
  units.by_site = method == Method::kSorensen && !units.by_scan;
  units.sites = &c.map.sites;
  units.scans = &c.map.scans;
  units.place_of_site = &c.place_of_site;
  units.place_position = &c.place_position;
  units.place_building = &c.place_building;
  units.place_floor = &c.place_floor;

  double top = -kInf;
  for (double lw : scores.log_weight) top = std::max(top, lw);
  if (!std::isfinite(top)) return loc;
  const UnitScores us = ScoreUnits(units, scores, kernel, top);
  const Neighbours n = Nearest(units, us, scores, method, kernel, k);
  const std::vector<double> share = PlaceOnLevel(units, n, scores, loc);
  AddTopMatches(units, us, n, share, scores, kernel, top, o.top_matches, loc);
  return loc;
}

}  // namespace rfs::fingerprint
