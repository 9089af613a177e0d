// The one description of the options that answer localisation queries
// (core/options.h): the localiser's methods, the tracker, a device's
// calibration and the evaluation over labelled queries. The ranges are what
// Validate() checks; the headers say why each default is what it is.

#include <string>

#include "fingerprint/device_calibration.h"
#include "fingerprint/evaluation.h"
#include "fingerprint/localizer.h"
#include "fingerprint/tracker.h"

namespace rfs::fingerprint {

std::string_view DivergenceName(Divergence divergence) {
  switch (divergence) {
    case Divergence::kSymmetric:
      return "symmetric";
    case Divergence::kQueryToSite:
      return "query-to-site";
    case Divergence::kSiteToQuery:
      return "site-to-query";
  }
  return "?";
}

std::string_view OneSidedApsName(OneSidedAps one_sided) {
  switch (one_sided) {
    case OneSidedAps::kNotHeardOutcome:
      return "not-heard-outcome";
    case OneSidedAps::kPresenceOnly:
      return "presence-only";
    case OneSidedAps::kIgnore:
      return "ignore";
  }
  return "?";
}

std::string_view HorusModelName(HorusModel model) {
  return model == HorusModel::kNotHeardAsValue ? "not-heard-as-value"
                                               : "heard-only";
}

std::string_view LevelSelectionName(LevelSelection selection) {
  return selection == LevelSelection::kFlat ? "flat" : "hierarchical";
}

std::string_view LevelEvidenceName(LevelEvidence evidence) {
  return evidence == LevelEvidence::kMethod ? "method" : "sorensen";
}

const OptionSchema<KlOptions>& KlOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<KlOptions>();
    s->Include(
         "smoothing", RFS_OPTION_FIELD(smoothing), SmoothingOptions::Schema())
        .AddEnum("divergence",
                 RFS_OPTION_FIELD(divergence),
                 EnumNames({Divergence::kSymmetric,
                            Divergence::kQueryToSite,
                            Divergence::kSiteToQuery},
                           DivergenceName),
                 "Which KL divergence compares a query with a site per AP: "
                 "both ways (the paper's), or one way only.")
        .AddEnum("one_sided",
                 RFS_OPTION_FIELD(one_sided),
                 EnumNames({OneSidedAps::kNotHeardOutcome,
                            OneSidedAps::kPresenceOnly,
                            OneSidedAps::kIgnore},
                           OneSidedApsName),
                 "An AP only one side heard: compared with the other side's "
                 "smoothed 'never heard' distribution, by heard / not heard "
                 "alone, or left out.")
        .Add("query_only_weight",
             RFS_OPTION_FIELD(query_only_weight),
             {.min = 0,
              .max = 100,
              .doc = "Weight of an AP the query heard and the site never did; "
                     "raising it rules such sites out harder."})
        .Add("site_only_weight",
             RFS_OPTION_FIELD(site_only_weight),
             {.min = 0,
              .max = 100,
              .doc = "Weight of an AP the site heard and the query did not."})
        .Add("max_ap_divergence",
             RFS_OPTION_FIELD(max_ap_divergence),
             {.unit = "nats",
              .min = 0,
              .max = 100,
              .doc = "Cap on one AP's divergence (0: none); bounds what one AP "
                     "that appeared or vanished can do to a match."})
        .Add("kernel_sigma",
             RFS_OPTION_FIELD(kernel_sigma),
             {.unit = "nats",
              .min = 0.01,
              .max = 100,
              .doc = "Kernel width: sites weigh exp(-(D - D_min) / sigma); "
                     "raising it averages more places, lowering it nears the "
                     "single best one."})
        .Add("k",
             RFS_OPTION_FIELD(k),
             {.min = 1,
              .max = 1000,
              .doc = "Places of largest kernel weight the regression uses."})
        .Add("site_only_cap",
             RFS_OPTION_FIELD(site_only_cap),
             {.unit = "nats",
              .min = 0,
              .max = 100,
              .doc = "Cap on the divergence of an AP the site heard and the "
                     "query did not (0: none): the price of believing it was "
                     "switched off since the survey."});
    return s;
  }();
  return *schema;
}

const OptionSchema<KnnOptions>& KnnOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<KnnOptions>();
    s->Add(
         "k",
         RFS_OPTION_FIELD(k),
         {.min = 1, .max = 1000, .doc = "Nearest places averaged (RADAR: 3)."})
        .Add("not_heard_rssi_dbm",
             RFS_OPTION_FIELD(not_heard_rssi_dbm),
             {.unit = "dBm",
              .min = -200,
              .max = 0,
              .doc = "The RSSI a scan that did not hear an AP counts as."});
    return s;
  }();
  return *schema;
}

const OptionSchema<HorusOptions>& HorusOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<HorusOptions>();
    s->AddEnum("model",
               RFS_OPTION_FIELD(model),
               EnumNames({HorusModel::kHeardOnly, HorusModel::kNotHeardAsValue},
                         HorusModelName),
               "A Gaussian of the readings a site received (Horus's), or of "
               "the RSSI over all its scans with not heard as "
               "not_heard_rssi_dbm.")
        .Add("min_std_db",
             RFS_OPTION_FIELD(min_std_db),
             {.unit = "dB",
              .min = 0.1,
              .max = 50,
              .doc = "Floor on a site's per-AP standard deviation, so an AP "
                     "read alike in every scan does not rule out every other "
                     "reading."})
        .Add("unheard_density_per_db",
             RFS_OPTION_FIELD(unheard_density_per_db),
             {.unit = "1/dB",
              .min = 1e-12,
              .max = 0.5,
              .doc = "Density of a reading of an AP the site never heard "
                     "(heard-only); lowering it rules such sites out harder."})
        .Add("not_heard_rssi_dbm",
             RFS_OPTION_FIELD(not_heard_rssi_dbm),
             {.unit = "dBm",
              .min = -200,
              .max = 0,
              .doc = "The RSSI a scan that did not hear an AP counts as "
                     "(not-heard-as-value)."})
        .Add("k",
             RFS_OPTION_FIELD(k),
             {.min = 1,
              .max = 1000,
              .doc = "The estimate is the centre of mass of the k most likely "
                     "places."});
    return s;
  }();
  return *schema;
}

const OptionSchema<SorensenOptions>& SorensenOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<SorensenOptions>();
    s->Add("k",
           RFS_OPTION_FIELD(k),
           {.min = 1,
            .max = 1000,
            .doc = "Nearest fingerprints (ties at the k-th included)."})
        .Add("exponent",
             RFS_OPTION_FIELD(exponent),
             {.min = 0.1,
              .max = 10,
              .doc = "The powed representation's exponent (the paper: e); "
                     "raising it weighs strong readings more."});
    return s;
  }();
  return *schema;
}

const OptionSchema<OffsetOptions>& OffsetOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<OffsetOptions>();
    s->Add("max_offset_db",
           RFS_OPTION_FIELD(max_offset_db),
           {.unit = "dB",
            .min = 0,
            .max = 60,
            .doc = "Bound on a device's level offset (phones differ by up to "
                   "about 10 dB)."})
        .Add("miss_penalty_db",
             RFS_OPTION_FIELD(miss_penalty_db),
             {.unit = "dB",
              .min = 0,
              .max = 100,
              .doc = "An AP only one side heard costs as if it were this far "
                     "off; raising it trusts which APs are heard more than "
                     "their levels."})
        .Add("min_common_aps",
             RFS_OPTION_FIELD(min_common_aps),
             {.min = 1,
              .max = 1000,
              .doc = "APs a site must share with the query to be compared."})
        .Add("min_heard_fraction",
             RFS_OPTION_FIELD(min_heard_fraction),
             {.min = 0,
              .max = 1,
              .doc = "A site's AP the query missed counts only when the site "
                     "hears it at least this share of its scans..."})
        .Add("threshold_margin_db",
             RFS_OPTION_FIELD(threshold_margin_db),
             {.unit = "dB",
              .min = 0,
              .max = 50,
              .doc = "...and this far above the query's weakest reading (a "
                     "phone's detection threshold hides weaker ones)."})
        .Add("likelihood_sites",
             RFS_OPTION_FIELD(likelihood_sites),
             {.min = 1,
              .max = 1000,
              .doc = "Best sites the offset likelihood mixes; raising it "
                     "hedges between places the query matches alike."})
        .Add("min_gain",
             RFS_OPTION_FIELD(min_gain),
             {.min = 0.1,
              .max = 1,
              .doc = "Smallest gain of the likelihood's grid."})
        .Add("max_gain",
             RFS_OPTION_FIELD(max_gain),
             {.min = 1, .max = 10, .doc = "Largest gain of that grid."})
        .Add("gain_step",
             RFS_OPTION_FIELD(gain_step),
             {.min = 0.001,
              .max = 1,
              .doc = "Step of the grid's gains (at most 200 steps)."})
        .Add("extra_std_db",
             RFS_OPTION_FIELD(extra_std_db),
             {.unit = "dB",
              .min = 0.01,
              .max = 20,
              .doc = "Added in quadrature to a site's spread of an AP's "
                     "readings, so an AP read alike in every scan does not "
                     "rule out every offset but one."})
        .Add("unheard_density_per_db",
             RFS_OPTION_FIELD(unheard_density_per_db),
             {.unit = "1/dB",
              .min = 1e-12,
              .max = 0.5,
              .doc = "Density of a reading of an AP the site never heard."});
    return s;
  }();
  return *schema;
}

const OptionSchema<LevelOptions>& LevelOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<LevelOptions>();
    s->AddEnum(
         "selection",
         RFS_OPTION_FIELD(selection),
         EnumNames({LevelSelection::kFlat, LevelSelection::kHierarchical},
                   LevelSelectionName),
         "In a map of several buildings or floors: the method's best "
         "places choose them (flat), or a vote decides building then floor "
         "before the method scores that floor's sites (hierarchical).")
        .AddEnum("evidence",
                 RFS_OPTION_FIELD(evidence),
                 EnumNames({LevelEvidence::kSorensen, LevelEvidence::kMethod},
                           LevelEvidenceName),
                 "What the hierarchical vote ranks sites by: the Sorensen "
                 "distance (cheap, the strongest simple classifier) or the "
                 "method's own scores.")
        .Add("vote_sites",
             RFS_OPTION_FIELD(vote_sites),
             {.min = 1,
              .max = 1000,
              .doc = "Sites that vote for building and floor; raising it "
                     "steadies the choice near a floor's edge."})
        .Add("vote_scans",
             RFS_OPTION_FIELD(vote_scans),
             {.doc = "The Sorensen vote's voters are the map's scan "
                     "fingerprints (when it keeps them) rather than its "
                     "sites."});
    return s;
  }();
  return *schema;
}

const OptionSchema<LocalizerOptions>& LocalizerOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<LocalizerOptions>();
    s->Include("kl", RFS_OPTION_FIELD(kl), KlOptions::Schema())
        .Include("knn", RFS_OPTION_FIELD(knn), KnnOptions::Schema())
        .Include("horus", RFS_OPTION_FIELD(horus), HorusOptions::Schema())
        .Include(
            "sorensen", RFS_OPTION_FIELD(sorensen), SorensenOptions::Schema())
        .Include("offset", RFS_OPTION_FIELD(offset), OffsetOptions::Schema())
        .Include("levels", RFS_OPTION_FIELD(levels), LevelOptions::Schema())
        .Add("top_matches",
             RFS_OPTION_FIELD(top_matches),
             {.min = 0,
              .max = 1000,
              .doc = "Best sites listed with each answer."});
    return s;
  }();
  return *schema;
}

Status LocalizerOptions::Validate() const {
  RFS_RETURN_IF_ERROR(Schema().Validate(*this));
  if (kl.single_scan_smoothing) {
    RFS_RETURN_IF_ERROR(SmoothingOptions::Schema().Validate(
        *kl.single_scan_smoothing, "kl.single_scan_smoothing"));
  }
  if (sorensen.min_rssi_dbm &&
      !(*sorensen.min_rssi_dbm >= -200 && *sorensen.min_rssi_dbm <= -20)) {
    return InvalidArgumentError("must be within [-200, -20] dBm",
                                "sorensen.min_rssi_dbm");
  }
  if ((offset.max_gain - offset.min_gain) / offset.gain_step > 200) {
    return InvalidArgumentError(
        "gives more than 200 steps from min_gain to max_gain",
        "offset.gain_step");
  }
  return Status::Ok();
}

const OptionSchema<CalibrationOptions>& CalibrationOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<CalibrationOptions>();
    s->Add("history_queries",
           RFS_OPTION_FIELD(history_queries),
           {.min = 1,
            .max = 10000,
            .doc = "Recent queries the fit uses; raising it steadies the "
                   "estimate, lowering it follows a phone's drift faster."})
        .Add("min_queries",
             RFS_OPTION_FIELD(min_queries),
             {.min = 1,
              .max = 10000,
              .doc = "Queries seen before the correction leaves the identity "
                     "(at most history_queries)."})
        .Add("max_offset_db",
             RFS_OPTION_FIELD(max_offset_db),
             {.unit = "dB",
              .min = 0,
              .max = 60,
              .doc = "Bound on the correction's offset."})
        .Add("min_gain",
             RFS_OPTION_FIELD(min_gain),
             {.min = 0.1,
              .max = 1,
              .doc = "Smallest gain the correction may take."})
        .Add("max_gain",
             RFS_OPTION_FIELD(max_gain),
             {.min = 1,
              .max = 10,
              .doc = "Largest gain the correction may take."})
        .Add("fit_gain",
             RFS_OPTION_FIELD(fit_gain),
             {.doc = "Fit the gain too (else it stays 1)."})
        .Add("prior_offset_std_db",
             RFS_OPTION_FIELD(prior_offset_std_db),
             {.unit = "dB",
              .min = 0.01,
              .max = 100,
              .doc = "The prior's spread about offset 0; lowering it shrinks "
                     "the correction toward the identity."})
        .Add("prior_gain_std",
             RFS_OPTION_FIELD(prior_gain_std),
             {.min = 0.001,
              .max = 10,
              .doc = "The prior's spread about gain 1."})
        .Add("max_match_cost_db2",
             RFS_OPTION_FIELD(max_match_cost_db2),
             {.unit = "dB^2",
              .min = 0.1,
              .max = 10000,
              .doc = "A query whose best site matches worse than this (mean "
                     "squared residual) teaches nothing."});
    return s;
  }();
  return *schema;
}

Status CalibrationOptions::Validate() const {
  RFS_RETURN_IF_ERROR(Schema().Validate(*this));
  if (min_queries > history_queries) {
    return InvalidArgumentError("must be at most history_queries (" +
                                    std::to_string(history_queries) +
                                    "), not " + std::to_string(min_queries),
                                "min_queries");
  }
  return Status::Ok();
}

const OptionSchema<TrackerOptions>& TrackerOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<TrackerOptions>();
    s->AddEnum("method",
               RFS_OPTION_FIELD(method),
               EnumNames({Method::kKl,
                          Method::kKnn,
                          Method::kWeightedKnn,
                          Method::kHorus,
                          Method::kSorensen},
                         MethodName),
               "The localisation method whose kernel weights each window "
               "multiplies into the belief.")
        .Add("speed_mps",
             RFS_OPTION_FIELD(speed_mps),
             {.unit = "m/s",
              .min = 0,
              .max = 100,
              .doc = "Motion std per second between windows (a walking "
                     "person: 1.2 m/s); raising it trusts the past less."})
        .Add("min_motion_m",
             RFS_OPTION_FIELD(min_motion_m),
             {.unit = "m",
              .min = 0.01,
              .max = 1000,
              .doc = "Motion std added whatever the time between windows."})
        .Add("reset_fraction",
             RFS_OPTION_FIELD(reset_fraction),
             {.min = 1e-6,
              .max = 0.9,
              .doc = "Share of the belief spread back over every site each "
                     "step, so a wrong lock is left; raising it forgets "
                     "faster."})
        .Add("prune_fraction",
             RFS_OPTION_FIELD(prune_fraction),
             {.min = 0,
              .max = 0.5,
              .doc = "Sites below this fraction of the largest belief are not "
                     "propagated (they stay reachable through the reset)."})
        .Add("temperature",
             RFS_OPTION_FIELD(temperature),
             {.min = 1,
              .max = 1000,
              .doc = "A window's log weights are divided by this; 1 trusts "
                     "each window as the localiser does, raising it smooths "
                     "more."});
    return s;
  }();
  return *schema;
}

Status TrackerOptions::Validate() const { return Schema().Validate(*this); }

std::string_view DeviceLevelsName(EvaluationOptions::DeviceLevels levels) {
  switch (levels) {
    case EvaluationOptions::DeviceLevels::kAsIs:
      return "as-is";
    case EvaluationOptions::DeviceLevels::kAlignEach:
      return "align-each";
    case EvaluationOptions::DeviceLevels::kCalibrate:
      return "calibrate";
  }
  return "?";
}

const OptionSchema<EvaluationOptions>& EvaluationOptions::Schema() {
  static const auto* schema = [] {
    using Levels = EvaluationOptions::DeviceLevels;
    auto* s = new OptionSchema<EvaluationOptions>();
    s->Add("exact_radius_m",
           RFS_OPTION_FIELD(exact_radius_m),
           {.unit = "m",
            .min = 0,
            .max = 100,
            .doc = "Without reference points, an estimate this close to the "
                   "truth counts as an exact point."})
        .Add("leave_one_out",
             RFS_OPTION_FIELD(leave_one_out),
             {.doc = "Answer each query without the sites near its true "
                     "position (regression between fingerprints)."})
        .Add("leave_out_radius_m",
             RFS_OPTION_FIELD(leave_out_radius_m),
             {.unit = "m",
              .min = 0,
              .max = 100,
              .doc = "Sites on the query's floor this close to it are left "
                     "out (leave_one_out)."})
        .AddEnum(
            "device_levels",
            RFS_OPTION_FIELD(device_levels),
            EnumNames({Levels::kAsIs, Levels::kAlignEach, Levels::kCalibrate},
                      DeviceLevelsName),
            "Uncalibrated devices: queries as they are, each aligned on "
            "its own offset, or per device a calibration its later "
            "queries get (as the server's /locate).")
        .Include("calibration",
                 RFS_OPTION_FIELD(calibration),
                 CalibrationOptions::Schema());
    return s;
  }();
  return *schema;
}

Status EvaluationOptions::Validate() const {
  RFS_RETURN_IF_ERROR(calibration.Validate().WithContext("calibration"));
  RFS_RETURN_IF_ERROR(Schema().Validate(*this));
  if (methods.empty()) {
    return InvalidArgumentError("no method to evaluate", "methods");
  }
  return Status::Ok();
}

}  // namespace rfs::fingerprint
