// Building and floor first: the level vote on the Sorensen evidence (or
// the method's own), the sites of other levels skipped, and Localizer::Score
// and ChooseLevels, which run it before the method.
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <tuple>
#include <vector>

#include "fingerprint/internal/localizer_compiled.h"

namespace rfs::fingerprint {

using internal::kInf;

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

}  // namespace rfs::fingerprint
