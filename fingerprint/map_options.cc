// The one description of the options that build, combine and compare
// fingerprint maps (core/options.h): the ranges Validate() checks, and the
// names, units and docs a map build's options and their table use. The
// headers say why each default is what it is.

#include <cmath>
#include <string>

#include "fingerprint/histogram.h"
#include "fingerprint/map_builder.h"
#include "fingerprint/map_change.h"

namespace rfs::fingerprint {

const OptionSchema<HistogramOptions>& HistogramOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<HistogramOptions>();
    s->Add("bin_width_db",
           RFS_OPTION_FIELD(bin_width_db),
           {.unit = "dB",
            .min = 0.5,
            .max = 20,
            .doc = "SNR histogram bin width (2 dB over 0-80 dB); wider bins "
                   "are fuller and coarser."})
        .Add("max_snr_db",
             RFS_OPTION_FIELD(max_snr_db),
             {.unit = "dB",
              .min = 10,
              .max = 200,
              .doc = "Top of the SNR axis; stronger readings go to the last "
                     "bin."})
        .Add("default_noise_floor_dbm",
             RFS_OPTION_FIELD(default_noise_floor_dbm),
             {.unit = "dBm",
              .min = -130,
              .max = -50,
              .doc = "Noise floor for readings that report none (phones); "
                     "raising it clips more weak readings into bin 0."});
    return s;
  }();
  return *schema;
}

Status HistogramOptions::Validate() const {
  RFS_RETURN_IF_ERROR(Schema().Validate(*this, "histogram"));
  if (max_snr_db < bin_width_db) {
    return InvalidArgumentError("must be at least bin_width_db",
                                "histogram.max_snr_db");
  }
  if (bins() > 256) {
    return InvalidArgumentError("gives " + std::to_string(bins()) +
                                    " bins up to max_snr_db (at most 256)",
                                "histogram.bin_width_db");
  }
  return Status::Ok();
}

const OptionSchema<SmoothingOptions>& SmoothingOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<SmoothingOptions>();
    s->Add("not_heard_prior",
           RFS_OPTION_FIELD(not_heard_prior),
           {.unit = "scans",
            .min = 0.001,
            .max = 100,
            .doc = "Pseudo-count of 'not heard' in the prior on hearing an "
                   "AP; raising it (and heard_prior) makes small windows' "
                   "heard / not-heard contrasts count for less."})
        .Add("heard_prior",
             RFS_OPTION_FIELD(heard_prior),
             {.unit = "scans",
              .min = 0.001,
              .max = 100,
              .doc = "Pseudo-count of 'heard' in that prior."})
        .Add("kde_bandwidth_db",
             RFS_OPTION_FIELD(kde_bandwidth_db),
             {.unit = "dB",
              .min = 0,
              .max = 20,
              .doc = "Kernel density bandwidth over the SNR axis (0: the raw "
                     "histogram); raising it forgives a few dB of device "
                     "offset, lowering it resolves sharper peaks."})
        .Add("floor_fraction",
             RFS_OPTION_FIELD(floor_fraction),
             {.min = 0.0001,
              .max = 0.5,
              .doc = "Share of the heard mass spread over every bin, so "
                     "readings far from all past ones stay possible; raising "
                     "it forgives outliers but blunts the histograms."});
    return s;
  }();
  return *schema;
}

Status SmoothingOptions::Validate() const {
  return Schema().Validate(*this, "smoothing");
}

const OptionSchema<MapBuilderOptions>& MapBuilderOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<MapBuilderOptions>();
    s->Add("site_spacing_m",
           RFS_OPTION_FIELD(site_spacing_m),
           {.unit = "m",
            .min = 0.25,
            .max = 50,
            .doc = "Distance between fingerprint sites along the path (the "
                   "paper: 2 m; 1 m by development walks)."})
        .Add("window_s",
             RFS_OPTION_FIELD(window_s),
             {.unit = "s",
              .min = 1,
              .max = 600,
              .doc = "Each site uses the scans of this window around the "
                     "robot's passage (the paper: 20 s; 10 s by development "
                     "walks)."})
        .Add("min_scans_per_site",
             RFS_OPTION_FIELD(min_scans_per_site),
             {.min = 1,
              .max = 10000,
              .doc = "Sites with fewer scans in their window are dropped."})
        .Add("max_pose_gap_s",
             RFS_OPTION_FIELD(max_pose_gap_s),
             {.unit = "s",
              .min = 0.05,
              .max = 600,
              .doc = "A scan between poses further apart than this is "
                     "dropped."})
        .Include("histogram",
                 RFS_OPTION_FIELD(histogram),
                 HistogramOptions::Schema());
    return s;
  }();
  return *schema;
}

Status MapBuilderOptions::Validate() const {
  RFS_RETURN_IF_ERROR(histogram.Validate());
  RFS_RETURN_IF_ERROR(Schema().Validate(*this));
  if (building && building->empty()) {
    return InvalidArgumentError("must be a non-empty name", "building");
  }
  return Status::Ok();
}

const OptionSchema<ReferenceMapOptions>& ReferenceMapOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<ReferenceMapOptions>();
    s->Include(
         "histogram", RFS_OPTION_FIELD(histogram), HistogramOptions::Schema())
        .Add("merge_radius_m",
             RFS_OPTION_FIELD(merge_radius_m),
             {.unit = "m",
              .min = 0,
              .max = 100,
              .doc = "Scans of one building and floor whose positions are "
                     "closer than this form one site."});
    return s;
  }();
  return *schema;
}

Status ReferenceMapOptions::Validate() const {
  RFS_RETURN_IF_ERROR(histogram.Validate());
  return Schema().Validate(*this);
}

std::string_view CombineWeightingName(CombineWeighting weighting) {
  return weighting == CombineWeighting::kChosen ? "chosen" : "age";
}

const OptionSchema<CombineOptions>& CombineOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<CombineOptions>();
    s->AddEnum("weighting",
               RFS_OPTION_FIELD(weighting),
               EnumNames({CombineWeighting::kAge, CombineWeighting::kChosen},
                         CombineWeightingName),
               "age: each site weighs 0.5^(age / half_life_days), newer "
               "surveys counting more; chosen: one weight per input map.")
        .Add("half_life_days",
             RFS_OPTION_FIELD(half_life_days),
             {.unit = "days",
              .min = 0.01,
              .max = 36500,
              .doc = "Age at which a survey's sites weigh half (age "
                     "weighting); raising it keeps old surveys relevant for "
                     "longer."})
        .Add("merge_radius_m",
             RFS_OPTION_FIELD(merge_radius_m),
             {.unit = "m",
              .min = 0,
              .max = 100,
              .doc = "Sites of different maps on one floor nearer than this "
                     "are pooled into one; the rest are kept, scaled by "
                     "their weight."});
    return s;
  }();
  return *schema;
}

Status CombineOptions::Validate() const {
  RFS_RETURN_IF_ERROR(Schema().Validate(*this));
  for (size_t i = 0; i < weights.size(); ++i) {
    if (!(weights[i] >= 0) || !std::isfinite(weights[i])) {
      return InvalidArgumentError("must be 0 or positive",
                                  "weights[" + std::to_string(i) + "]");
    }
  }
  return Status::Ok();
}

const OptionSchema<ChangeOptions>& ChangeOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<ChangeOptions>();
    s->Add("match_radius_m",
           RFS_OPTION_FIELD(match_radius_m),
           {.unit = "m",
            .min = 0.01,
            .max = 100,
            .doc = "Sites of the two maps on one floor within this distance "
                   "are compared."})
        .Add("min_heard_fraction",
             RFS_OPTION_FIELD(min_heard_fraction),
             {.min = 0.01,
              .max = 1,
              .doc = "An AP counts as heard at a site when at least this "
                     "share of its scans heard it."})
        .Add("shift_threshold_db",
             RFS_OPTION_FIELD(shift_threshold_db),
             {.unit = "dB",
              .min = 0.1,
              .max = 100,
              .doc = "An AP heard on both sides is reported as shifted when "
                     "the RMS change of its mean RSSI over the site pairs "
                     "exceeds this (noise and a new scanner give 1-3 dB)."})
        .Add("min_site_pairs",
             RFS_OPTION_FIELD(min_site_pairs),
             {.min = 1,
              .max = 10000,
              .doc = "Site pairs that must hear an AP before it is reported "
                     "(appeared: after; vanished: before; shifted: both)."});
    return s;
  }();
  return *schema;
}

Status ChangeOptions::Validate() const { return Schema().Validate(*this); }

}  // namespace rfs::fingerprint
