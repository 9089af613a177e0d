#ifndef RFS_FINGERPRINT_MAP_CHANGE_H_
#define RFS_FINGERPRINT_MAP_CHANGE_H_

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/ids.h"
#include "core/options.h"
#include "core/status.h"
#include "core/time.h"
#include "fingerprint/fingerprint_map.h"

namespace rfs::fingerprint {

// Radio environments change (APs are added, moved, switched off), which is
// why the robot re-surveys. These combine several surveys of one floor into
// one map and report what changed between two.

enum class CombineWeighting {
  kAge,  // Each site weighs 0.5^(age / half_life) (newer surveys count more).
  kChosen,  // One weight per input map, chosen by the analyst.
};
// "age", "chosen".
std::string_view CombineWeightingName(CombineWeighting weighting);

struct CombineOptions {
  CombineWeighting weighting = CombineWeighting::kAge;
  // kChosen: one weight per map, >= 0; 0 leaves a map out.
  std::vector<double> weights;
  // kAge: ages are counted back from this time (unset: the newest site's).
  std::optional<Time> reference_time;
  // Raising it keeps old surveys relevant for longer.
  double half_life_days = 30;
  // Sites of different maps on one floor (of one building, by name) nearer
  // than this are pooled into
  // one site (counts added with their weights, position the weighted mean);
  // the rest are kept as they are, their counts scaled by their weight. A
  // scaled-down site is smoothed more (its evidence counts for less).
  double merge_radius_m = 1.0;

  // Every option but the weights (a list) and the reference time
  // (fingerprint/map_options.cc).
  static const OptionSchema<CombineOptions>& Schema();
  // InvalidArgument naming the field: the schema's ranges, then each
  // weight ("weights[2]").
  Status Validate() const;
};

struct CombineSummary {
  int input_sites = 0;
  int output_sites = 0;
  int pooled_sites = 0;   // Output sites made of more than one input site.
  int dropped_sites = 0;  // Weight 0.
  std::vector<double> mean_site_weight;  // Per input map.
};

struct CombinedMap {
  FingerprintMap map;  // Site::source: the input map that weighed most.
  CombineSummary summary;
};

// Combines maps built with the same HistogramOptions: several surveys of one
// floor, or the surveys of every floor of a campus (each site keeps its
// building and floor; the output's buildings are the inputs', by name, in
// order of first appearance). Errors:
// InvalidArgument for bad options, no maps, a map that fails Validate(),
// maps with different histograms, kChosen without one weight per map;
// FailedPrecondition when every weight is 0.
StatusOr<CombinedMap> CombineMaps(const std::vector<FingerprintMap>& maps,
                                  const CombineOptions& options = {});

struct ChangeOptions {
  // Sites of the two maps on one floor within this distance are compared.
  double match_radius_m = 2.0;
  // An AP counts as heard at a site when at least this share of the site's
  // scans heard it (weaker ones come and go with noise).
  double min_heard_fraction = 0.3;
  // An AP heard on both sides is reported as shifted when the root mean
  // square, over the site pairs that both heard it, of its change in mean
  // RSSI exceeds this (an AP moved a few metres changes by more near its
  // old and new places; temporal noise and a new scanner give 1-3 dB).
  double shift_threshold_db = 6.0;
  // Evidence needed: site pairs that hear the AP (appeared: after; vanished:
  // before; shifted: both).
  int min_site_pairs = 2;

  static const OptionSchema<ChangeOptions>& Schema();
  // InvalidArgument naming the field ("shift_threshold_db").
  Status Validate() const;
};

enum class ApChangeKind { kAppeared, kVanished, kShifted };
std::string_view ApChangeKindName(ApChangeKind kind);  // "appeared", ...

struct ApChangeEntry {
  Bssid bssid;
  std::string ssid;
  ApChangeKind kind = ApChangeKind::kShifted;
  // kShifted: RMS and median of (after - before) mean RSSI over the pairs
  // that both heard it; kAppeared / kVanished: 0.
  double rms_shift_db = 0;
  double median_shift_db = 0;
  int pairs_before = 0;  // Matched pairs whose before-site heard it.
  int pairs_after = 0;
  int pairs_both = 0;
};

struct MapChangeReport {
  int matched_pairs = 0;  // After-sites with a before-site within reach.
  int aps_compared = 0;   // Heard on at least one side at a matched pair.
  std::vector<ApChangeEntry> changes;  // Appeared, vanished, shifted.
  // One paragraph for people.
  std::string ToString() const;
};

// What changed from `before` to `after` (both of one floor, one frame; maps
// with different histograms compare too, through counts and means).
// Errors: InvalidArgument for bad options or a map that fails Validate();
// FailedPrecondition when no site pair is within match_radius_m.
StatusOr<MapChangeReport> CompareMaps(const FingerprintMap& before,
                                      const FingerprintMap& after,
                                      const ChangeOptions& options = {});

}  // namespace rfs::fingerprint

#endif  // RFS_FINGERPRINT_MAP_CHANGE_H_
