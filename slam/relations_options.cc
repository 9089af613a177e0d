// The one description of the relative-error evaluation's options
// (core/options.h): the ranges Validate() checks, and the names, units and
// docs. Spans of time are offered in seconds.

#include "slam/relations.h"

namespace rfs::slam {

const OptionSchema<RelationGeneratorOptions>&
RelationGeneratorOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<RelationGeneratorOptions>();
    s->Add("max_distance_m",
           RFS_OPTION_FIELD(max_distance_m),
           {.unit = "m",
            .min = 0.01,
            .max = 100,
            .doc = "Pairs of reference poses at most this far apart become "
                   "relations (their scans overlap); raising it adds longer "
                   "relations and more of them."})
        .Add("min_separation_s",
             RFS_OPTION_FIELD(min_separation),
             {.unit = "s",
              .min = 0,
              .max = 86400,
              .doc = "Pairs closer in time are skipped (0: consecutive poses "
                     "count); raising it keeps the loop revisits alone."})
        .Add("max_relations_per_pose",
             RFS_OPTION_FIELD(max_relations_per_pose),
             {.min = 0,
              .max = 1000000,
              .doc = "Relations per pose, the nearest in time first (0: no "
                     "cap), against a robot standing still."});
    return s;
  }();
  return *schema;
}

Status RelationGeneratorOptions::Validate() const {
  return Schema().Validate(*this, "RelationGeneratorOptions");
}

const OptionSchema<RelationErrorOptions>& RelationErrorOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<RelationErrorOptions>();
    s->Add("max_time_difference_s",
           RFS_OPTION_FIELD(max_time_difference),
           {.unit = "s",
            .min = 0,
            .max = 60,
            .doc = "An estimate pose stands for a relation's time only this "
                   "close to it; relations with an end further from every "
                   "estimate pose are skipped and counted."})
        .Add("revisit_min_path_m",
             RFS_OPTION_FIELD(revisit_min_path_m),
             {.unit = "m",
              .min = 0,
              .max = 100000,
              .doc = "A relation is a loop revisit when the robot travelled "
                     "at least this far between its poses; raising it keeps "
                     "only the longer loops."});
    return s;
  }();
  return *schema;
}

Status RelationErrorOptions::Validate() const {
  return Schema().Validate(*this, "RelationErrorOptions");
}

}  // namespace rfs::slam
