#ifndef RFS_FINGERPRINT_LOCALIZER_H_
#define RFS_FINGERPRINT_LOCALIZER_H_

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/options.h"
#include "core/records.h"
#include "core/status.h"
#include "fingerprint/fingerprint_map.h"
#include "fingerprint/histogram.h"

namespace rfs::fingerprint {

// The localisation methods, all behind one interface (Localizer::Locate).
enum class Method {
  // Mirowski et al., "KL-Divergence Kernel Regression for Non-Gaussian
  // Fingerprint Based Localization" (IPIN 2011): per-AP SNR distributions,
  // symmetrised KL divergence, kernel regression.
  kKl,
  // RADAR (Bahl and Padmanabhan, INFOCOM 2000): the k nearest places in
  // signal space (Euclidean distance of mean RSSI vectors), averaged.
  kKnn,
  // The same neighbours weighted by inverse signal distance.
  kWeightedKnn,
  // Horus (Youssef and Agrawala, MobiSys 2005): per-AP Gaussian likelihood of
  // the readings, the most likely place (centre of mass of the best k).
  kHorus,
  // Torres-Sospedra et al., "Comprehensive analysis of distance and
  // similarity measures for Wi-Fi fingerprinting indoor positioning
  // systems" (Expert Systems with Applications 42(23), 2015): the "powed"
  // representation of RSSI ((rssi - min)^e, not heard 0) compared by the
  // Sorensen (Bray-Curtis) distance sum |p - q| / sum (p + q); the k nearest
  // fingerprints (sites, ties at the k-th included), their building and
  // floor by majority, the centroid of those on it.
  kSorensen,
};

// "kl", "knn", "wknn", "horus", "sorensen".
std::string_view MethodName(Method method);
// InvalidArgument naming the choices for anything else.
StatusOr<Method> ParseMethod(std::string_view text);
std::vector<Method> AllMethods();

// Which KL divergence compares a query q with a site s, per AP.
enum class Divergence {
  // KL(q||s) + KL(s||q) (Jeffreys), as the paper and its patent (US
  // 8,463,291, "symmetrized Kullback-Leibler divergence") use: a site is
  // charged both for query mass it cannot explain and for its own mass the
  // query lacks.
  kSymmetric,
  kQueryToSite,  // KL(q||s) only: how badly the site explains the query.
  kSiteToQuery,  // KL(s||q) only.
};
// "symmetric", "query-to-site", "site-to-query".
std::string_view DivergenceName(Divergence divergence);

// How an AP heard by only one side (the query or the site) enters the
// divergence.
enum class OneSidedAps {
  // With the other side's smoothed "never heard" distribution
  // (SmoothingOptions): not heard with probability (n + not_heard_prior) /
  // (n + not_heard_prior + heard_prior) for its n scans, the rest spread
  // uniformly over the bins. Every AP of the union enters; its weight is
  // query_only_weight or site_only_weight.
  kNotHeardOutcome,
  // The same, but only the heard / not-heard probabilities are compared:
  // the side that never heard the AP has no information on its SNR
  // histogram, so its shape is taken to be the other side's.
  kPresenceOnly,
  // Only APs both sides heard count, their divergence averaged (a common
  // heuristic; for comparison: it cannot tell a site that hears none of the
  // query's APs from one that hears them all).
  kIgnore,
};
// "not-heard-outcome", "presence-only", "ignore".
std::string_view OneSidedApsName(OneSidedAps one_sided);

struct KlOptions {
  // Defaults chosen on a development split of UJI month 01 (fingerprints
  // from sets 1-5, queries from sets 6-10; docs/algorithms.md), never on the
  // test protocols.
  SmoothingOptions smoothing;
  Divergence divergence = Divergence::kSymmetric;
  OneSidedAps one_sided = OneSidedAps::kNotHeardOutcome;
  // Weight of the divergence of an AP the query heard but the site never
  // did. Such an AP contradicts the site: the site's not-heard probability
  // rests on all its scans, but the KL of the two smoothed distributions
  // grows only with its logarithm. 2 makes these contradictions count about
  // as a likelihood of the readings would (Horus multiplies a small density
  // per reading); 1 is the plain union. On the development split 1 gave
  // 14 % more mean error (0.54 m against 0.47 m), 3 a lower exact-point
  // rate.
  double query_only_weight = 2.0;
  // Weight of the divergence of an AP the site heard but the query did not
  // (a short window misses weak APs, and APs switch off): 1, the plain
  // symmetric divergence, was best once sites are kept per passage.
  double site_only_weight = 1.0;
  // Cap on one AP's divergence, nats (0: none). Bounds what one AP that
  // appeared or vanished since the survey can do to a match; on UJI every
  // cap tried (1-8 nats) cost accuracy, one-sided APs being informative.
  double max_ap_divergence = 0;
  // Kernel width, nats: site weights exp(-(D - D_min) / sigma). Raising it
  // averages more places (pulled between places: better between reference
  // points, worse at them); lowering it approaches the single best place.
  // 3 is the smallest width at which KL's mean error was no worse than the
  // best baseline's on both development protocols (queries at reference
  // points, and leave-one-point-out).
  double kernel_sigma = 3.0;
  // The regression uses the k places of largest kernel weight.
  int k = 3;
  // Bound on the divergence of an AP the site heard and the query did not,
  // nats (0: none). Such an AP is evidence against the site, unless it was
  // switched off since the survey: the bound is the price of believing that,
  // so a site is not ruled out by every AP that has vanished (the right
  // site hears all of them). Unlike max_ap_divergence it leaves the APs
  // both sides heard, and those only the query heard, alone. 3 nats on the
  // development split, with each third of the APs (by BSSID) removed from
  // the queries in turn: mean error 0.758 -> 0.693 m, against 0.642 m for
  // maps that never had those APs, for 0.8 % more error with every AP
  // present (docs/algorithms.md).
  double site_only_cap = 3.0;
  // The smoothing of a query of one scan (a phone's), in place of
  // `smoothing` (which windows of several scans and every site keep). One
  // scan's histogram is a spike per AP: a wider kernel (3 dB) lets it meet
  // a site's peak a few dB off, and weaker priors (0.1) let its one draw
  // say "heard" or "not heard" more firmly than a window's rule would
  // (0.75 not heard for an AP one scan missed, against 0.92 here). Chosen
  // on the development splits (UJI's at the reference points, the office's
  // and the campus's walks; docs/algorithms.md): dev mean 0.973 -> 0.916
  // m, 0.603 -> 0.599 m, 0.540 -> 0.543 m. Unset: as a window.
  std::optional<SmoothingOptions> single_scan_smoothing =
      SmoothingOptions{.not_heard_prior = 0.1,
                       .heard_prior = 0.1,
                       .kde_bandwidth_db = 3.0,
                       .floor_fraction = 0.01};

  // Every option but single_scan_smoothing (an optional struct; Validate
  // checks it against SmoothingOptions::Schema()).
  static const OptionSchema<KlOptions>& Schema();
};

struct KnnOptions {
  int k = 3;  // RADAR averaged k = 3 neighbours.
  // The RSSI a scan that did not hear an AP counts as (below every reading).
  double not_heard_rssi_dbm = -100;

  static const OptionSchema<KnnOptions>& Schema();
};

// How Horus models an AP at a site.
enum class HorusModel {
  // A Gaussian of the readings received (Youssef and Agrawala's parametric
  // model); only the query's readings enter, and a reading of an AP the
  // site never heard gets the density unheard_density_per_db.
  kHeardOnly,
  // A Gaussian of the RSSI over all of a site's scans, a scan that did not
  // hear the AP counting as not_heard_rssi_dbm; every AP of the map enters
  // (the usual "replace 100 by -100" implementation; see docs/algorithms.md
  // for how the two compare).
  kNotHeardAsValue,
};
// "heard-only", "not-heard-as-value".
std::string_view HorusModelName(HorusModel model);

struct HorusOptions {
  HorusModel model = HorusModel::kHeardOnly;
  // Floor on the per-AP standard deviation: an AP with constant readings at a
  // site would otherwise rule out every other reading.
  double min_std_db = 3.0;
  // kHeardOnly: density of a reading of an AP the site never heard. Lowering
  // it makes such readings rule sites out harder.
  double unheard_density_per_db = 1e-4;
  // kNotHeardAsValue: the RSSI a scan that did not hear an AP counts as.
  double not_heard_rssi_dbm = -100;
  int k = 1;  // Centre of mass of the k most likely places.

  static const OptionSchema<HorusOptions>& Schema();
};

struct SorensenOptions {
  // Neighbours (fingerprints). 5 on the development splits: best on UJI's
  // leave-one-out split and the office walk, within 3 % of the best on the
  // campus walk (7) and 7 % on UJI's split at the reference points (1)
  // (docs/algorithms.md).
  int k = 5;
  // The powed representation's zero, dBm: (rssi - min_rssi_dbm)^exponent,
  // a reading at or below it counting as not heard. Unset: the map's lowest
  // mean RSSI minus 1 dB, as the paper takes the database's minimum.
  std::optional<double> min_rssi_dbm;
  // The paper's beta = e: raising it weighs strong readings more.
  double exponent = 2.718281828459045;

  // Every option but min_rssi_dbm (optional; Validate checks it).
  static const OptionSchema<SorensenOptions>& Schema();
};

// How building and floor are chosen in a map of several.
enum class LevelSelection {
  // The method scores every site; its k best places choose the building
  // (most weight), then the floor within it, and the position is
  // regressed over the places on that floor only.
  kFlat,
  // Building, then floor, each decided by its own evidence before the
  // method compares the query with any site: a vote of the vote_sites best
  // sites under the level evidence (below) for the building, then of that
  // building's vote_sites best for the floor; the method then scores only
  // the sites of that floor (the rest are pruned), and regresses there.
  kHierarchical,
};
// "flat", "hierarchical".
std::string_view LevelSelectionName(LevelSelection selection);

// The evidence that decides building and floor in kHierarchical.
enum class LevelEvidence {
  // The Sorensen distance of powed RSSI (SorensenOptions): cheap (one pass
  // over the site entries the query shares) and the strongest classifier
  // of the simple methods.
  kSorensen,
  // The method's own scores over every site (for comparison; KL then
  // costs as much as kFlat).
  kMethod,
};
// "sorensen", "method".
std::string_view LevelEvidenceName(LevelEvidence evidence);

struct LevelOptions {
  LevelSelection selection = LevelSelection::kHierarchical;
  LevelEvidence evidence = LevelEvidence::kSorensen;
  // Sites that vote for building and floor (each one vote). Raising it
  // steadies the decision near a floor's or building's edge, lowering it
  // follows the nearest fingerprints.
  int vote_sites = 5;
  // kSorensen: the voters are the map's scan fingerprints (when it keeps
  // them) rather than its sites.
  bool vote_scans = true;

  static const OptionSchema<LevelOptions>& Schema();
};

// The level-independent comparison behind EstimateOffset: a phone that
// reads every AP some dB lower (or higher) than the survey's scanner
// matches a site by the differences of its readings, not their levels.
// Then the likelihood of the query's readings under each (offset, gain) of
// a grid, over the best sites of that comparison (OffsetLikelihood).
struct OffsetOptions {
  // Bound on the offset, dB (phones differ by up to about 10 dB); the
  // likelihood grid spans it in whole dB.
  double max_offset_db = 20;
  // The cost of an AP only one side heard, as if it were this far off, dB.
  // Raising it trusts which APs are heard more than their levels.
  double miss_penalty_db = 10;
  // A site needs this many APs in common with the query.
  int min_common_aps = 3;
  // A site's AP the query did not hear counts as missed only when the site
  // hears it at least this fraction of its scans and, after the offset,
  // this far above the query's weakest reading (a phone's detection
  // threshold hides weaker ones), dB.
  double min_heard_fraction = 0.5;
  double threshold_margin_db = 5;
  // The likelihood: the sites it mixes (the best of the comparison above,
  // equally likely a priori). Raising it hedges between places whose
  // patterns the query matches alike, lowering it trusts the best match.
  int likelihood_sites = 5;
  // Its gains: min_gain to max_gain in steps of gain_step.
  double min_gain = 0.7;
  double max_gain = 1.4;
  double gain_step = 0.05;
  // A site's readings of an AP are Gaussian about their mean with their
  // spread and this much more in quadrature, dB (rounding to whole dB, a
  // site's few scans; keeps an AP read alike in every scan from ruling
  // out every offset but one).
  double extra_std_db = 2;
  // The density of a reading of an AP the site never heard, per dB.
  double unheard_density_per_db = 1e-3;

  static const OptionSchema<OffsetOptions>& Schema();
};

struct LocalizerOptions {
  KlOptions kl;
  KnnOptions knn;
  HorusOptions horus;
  SorensenOptions sorensen;
  OffsetOptions offset;
  // Only matters for maps of more than one building or floor.
  LevelOptions levels;
  // Sites listed in Location::top_matches.
  int top_matches = 5;

  // The options' one description, each sub-struct's under its member's
  // name ("kl.kernel_sigma"; fingerprint/localizer_options.cc).
  static const OptionSchema<LocalizerOptions>& Schema();
  // InvalidArgument naming the field ("kl.kernel_sigma"): the schema's
  // ranges, then kl.single_scan_smoothing, sorensen.min_rssi_dbm and the
  // offset grid's size.
  Status Validate() const;
};

// One candidate site of an answer.
struct Match {
  int site = 0;  // Index into the map's sites.
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  std::optional<int> building;  // Index into the map's buildings.
  std::optional<int> floor;
  // The method's dissimilarity: KL divergence (nats), signal distance (dB),
  // or negative log-likelihood (nats, up to a constant). Lower is better.
  double score = 0;
  // Share of the position estimate (0 for a site outside the best k places).
  double weight = 0;
};

// A localisation answer. Sites at the same position and floor (passages of
// one place) count as one place: their kernel weights add up (a mixture),
// and k counts places.
struct Location {
  Method method = Method::kKl;
  // In the map's frame, on `floor` of `building` (the position is never a
  // mean over places of different floors or buildings).
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  std::optional<int> building;  // Index into the map's buildings.
  std::optional<int> floor;
  // Share of the evidence for the building and the floor (within the
  // building) given: the vote share (kHierarchical) or the weight share of
  // the best places (kFlat); 1 when the map has only one.
  double building_confidence = 1;
  double floor_confidence = 1;
  // Weighted spread of the places behind the estimate: sqrt(sum w |x_i -
  // x|^2 / sum w), metres; 0 when one place takes all the weight.
  double uncertainty_m = 0;
  std::vector<Match> top_matches;  // Best first.
  int scans = 0;                   // In the query window.
  int aps_heard = 0;    // Distinct APs the query heard that the map knows.
  int aps_unknown = 0;  // Distinct APs the query heard that the map lacks.
};

// Per-call variations.
// How a device's readings map to the survey scanner's: it reads rssi' =
// -60 + gain * (rssi + 60) + offset_db for what the scanner reads as rssi
// (dBm), so rssi = (rssi' + 60 - offset_db) / gain - 60.
struct LevelCorrection {
  double offset_db = 0;
  double gain = 1;
  // The weakest level the device hears, in the scanner's levels (its
  // detection threshold, corrected): KL then takes a site's AP heard below
  // it, which the device could not have heard, as no evidence against the
  // site. Unset: every AP counts.
  std::optional<double> floor_dbm;
  // The readings of `window` as the survey's scanner would report them.
  std::vector<WifiScan> Apply(const std::vector<WifiScan>& window) const;
};

// Building and floor as kHierarchical decides them for a query
// (Localizer::ChooseLevels).
struct LevelChoice {
  // False when there was nothing to decide (a map of one building and
  // floor, kFlat, or LevelEvidence::kMethod, where each method decides).
  bool decided = false;
  std::optional<int> building;  // Index into the map's buildings.
  std::optional<int> floor;
  double building_confidence = 1;  // Vote shares.
  double floor_confidence = 1;
};

struct LocateOptions {
  // Sites to leave out (indices, any order): leave-one-out evaluation.
  std::vector<int> excluded_sites;
  // The device's correction (a DeviceCalibrator's), applied to the readings
  // first.
  std::optional<LevelCorrection> correction;
  // Then removes the query's own offset (EstimateOffset) from its readings:
  // a level-independent alignment for a device nobody calibrated. A query
  // no site shares enough APs with is left as it is.
  bool align_offset = false;
  // The level choice ChooseLevels made for this query with these options,
  // to use instead of deciding again (several methods on one query).
  std::optional<LevelChoice> levels;
};

// Scores of every site for one query. log_weight is the method's log kernel
// weight, up to a constant: KL -D / sigma, Horus the log-likelihood, kNN
// -d^2 / (2 (4 dB)^2), Sorensen -D / 0.05 (for the tracker; the
// nearest-neighbour methods' own estimates use ranks).
struct SiteScores {
  // As Match::score; +inf when excluded or pruned (another building or
  // floor than kHierarchical chose).
  std::vector<double> score;
  std::vector<double> log_weight;  // -inf when excluded or pruned.
  int scans = 0;
  int aps_heard = 0;
  int aps_unknown = 0;
  // kHierarchical in a map of several buildings or floors: the choice and
  // its vote shares.
  bool levels_chosen = false;
  std::optional<int> building;
  std::optional<int> floor;
  double building_confidence = 1;
  double floor_confidence = 1;
  // Sorensen in a map that keeps scan fingerprints: the distance of each
  // (+inf when excluded or pruned); its estimate uses these, the rest of
  // SiteScores the sites.
  std::vector<double> fingerprint_score;
};

// The log-likelihood of a query's readings as a function of the device's
// transfer (LevelCorrection's offset and gain), on a grid.
struct OffsetLikelihood {
  double first_offset_db = 0;  // Offsets first + i * step, i < offsets.
  double offset_step_db = 1;
  int offsets = 0;
  double first_gain = 1;  // Gains first + j * step, j < gains.
  double gain_step = 0;
  int gains = 0;
  // [j * offsets + i], nats per scan of the window (the scans of one
  // window, taken at one place within seconds, are not independent
  // evidence: a window counts as one observation).
  std::vector<double> per_scan;
  bool SameGrid(const OffsetLikelihood& other) const;
};

// A query's level offset against the map (Localizer::EstimateOffset).
struct OffsetEstimate {
  // The query's readings minus the map's, dB (within +-max_offset_db), by
  // the level-independent comparison (for one query on its own:
  // LocateOptions::align_offset).
  double offset_db = 0;
  int site = -1;  // The site that gave it.
  int common_aps = 0;
  double cost_db2 = 0;  // Its mean squared residual, penalties included.
  // Per AP both heard there: the site's mean RSSI and the query's, dBm.
  std::vector<std::pair<double, double>> pairs;
  // The readings' log-likelihood over offsets and gains, a mixture over the
  // likelihood_sites best sites: at each site an AP it hears in a fraction
  // f of its scans is heard by the device with probability f, at a level
  // Gaussian about the site's mean (its spread and extra_std_db); a scan
  // that did not hear it has the probability that the site missed it or
  // that its level fell below the device's threshold (the query's weakest
  // reading) or the map's weakest (what the scanner could not have
  // reported). Censoring on both sides is thus in the model, and no
  // reading is chosen by its own level (choosing the APs a query heard
  // well biases an offset high). A device's queries add these up
  // (DeviceCalibrator).
  OffsetLikelihood likelihood;
};

// Answers localisation queries on one fingerprint map. Create compiles the
// map once (smoothed distributions and their logarithms, mean RSSI vectors,
// Gaussian parameters); a query then costs O(sum over sites of the APs
// heard there) plus O(bins) for each AP both a site and the query heard.
// Immutable after Create: every method is const and thread-safe, and copies
// share the compiled map.
class Localizer {
 public:
  // InvalidArgument for bad options or a map that fails Validate() (the
  // context starts with "fingerprint map").
  static StatusOr<Localizer> Create(FingerprintMap map,
                                    const LocalizerOptions& options = {});

  // Locates a query: the readings of a window of scans (one or more, any
  // order; a BSSID twice in one scan counts once, the stronger reading).
  // Readings of BSSIDs the map lacks are counted and ignored, and so are
  // readings weaker than any the map holds (a device more sensitive than
  // the survey's scanner hears APs the map cannot place). Errors:
  // InvalidArgument for an empty window, a window without readings, a
  // reading out of range ("scans[2].readings[0].rssi_dbm"), an excluded site
  // out of range; FailedPrecondition when the map knows none of the query's
  // APs or every site is excluded.
  StatusOr<Location> Locate(const std::vector<WifiScan>& window,
                            Method method,
                            const LocateOptions& locate = {}) const;

  // Every site's score for a query (errors as Locate).
  StatusOr<SiteScores> Score(const std::vector<WifiScan>& window,
                             Method method,
                             const LocateOptions& locate = {}) const;

  // The building and floor kHierarchical chooses for a query (errors as
  // Locate); `decided` false when there is nothing to choose.
  StatusOr<LevelChoice> ChooseLevels(const std::vector<WifiScan>& window,
                                     const LocateOptions& locate = {}) const;

  // The estimate from per-site log weights (the tracker reweights them):
  // places weighted by the sum of exp(log_weight - max) over their sites
  // (kKnn: the k nearest places, equal weights; kWeightedKnn: 1 / distance,
  // from `score`; kSorensen: the k nearest sites), the best k places, the
  // building with the most weight and the floor with the most weight in
  // it, the weighted mean and spread on that floor. The level choice and
  // confidences of `scores` (kHierarchical) are kept.
  Location Estimate(const SiteScores& scores, Method method) const;

  // The query's level offset by the comparison of OffsetOptions: for each
  // site, delta = the mean difference of the query's and the site's mean
  // RSSI over the APs both heard, and as cost the mean square of the
  // differences about it, an AP heard by one side only counting as
  // miss_penalty_db off; the site of least cost gives the estimate. It
  // does not depend on the query's absolute levels: a phone's offset shifts
  // delta, not the cost. Errors as Score; FailedPrecondition when no site
  // shares min_common_aps APs with the query. The likelihood (see
  // OffsetEstimate) costs O(likelihood_sites x APs x grid cells).
  StatusOr<OffsetEstimate> EstimateOffset(
      const std::vector<WifiScan>& window) const;

  const FingerprintMap& map() const;
  const LocalizerOptions& options() const;

 private:
  struct Compiled;
  explicit Localizer(std::shared_ptr<const Compiled> c) : c_(std::move(c)) {}
  std::shared_ptr<const Compiled> c_;
};

}  // namespace rfs::fingerprint

#endif  // RFS_FINGERPRINT_LOCALIZER_H_
