// The one description of the pose-graph solver's options (core/options.h):
// the ranges Validate() checks, and the names, units and docs a run spec and
// the API's option tables use. optimizer.h says why each default is what it
// is.

#include "slam/pose_graph/optimizer.h"

namespace rfs::slam {
namespace {

// What is minimised, by which solver, from where.
void AddProblem(OptionSchema<PoseGraphOptions>& s) {
  s.AddEnum("objective",
            RFS_OPTION_FIELD(objective),
            EnumNames({PoseGraphObjective::kChi2,
                       PoseGraphObjective::kG2oEdgeSe2,
                       PoseGraphObjective::kSeSync},
                      PoseGraphObjectiveName),
            "The cost minimised: the chi2 of the full information "
            "matrices, g2o's EdgeSE2 errors, or SE-Sync's objective.")
      .AddEnum("optimizer",
               RFS_OPTION_FIELD(optimizer),
               EnumNames({PoseGraphOptimizer::kCeres, PoseGraphOptimizer::kSgd},
                         PoseGraphOptimizerName),
               "Ceres Levenberg-Marquardt, or the stochastic gradient "
               "descent of Olson 2006 / Grisetti 2007 (TORO), as the paper "
               "compared.")
      .AddEnum("initialization",
               RFS_OPTION_FIELD(initialization),
               EnumNames({PoseGraphInitialization::kChordal,
                          PoseGraphInitialization::kGiven},
                         PoseGraphInitializationName),
               "Start from the chordal relaxation (independent of the "
               "odometry's drift) or from the poses as given.")
      .AddEnum("robust_loss",
               RFS_OPTION_FIELD(robust_loss),
               EnumNames(
                   {RobustLoss::kCauchy, RobustLoss::kHuber, RobustLoss::kNone},
                   RobustLossName),
               "Robust loss on the factors marked robust (the QR "
               "sightings): an outlier, such as a code posted at the wrong "
               "place, is down-weighted once the rest of the graph "
               "disagrees with it.")
      .Add("robust_loss_scale",
           RFS_OPTION_FIELD(robust_loss_scale),
           {.min = 0.1,
            .max = 100,
            .doc = "Where the loss starts to discount, in whitened units "
                   "(sigmas); lowering it discounts good sightings too."})
      .Add("robust_edges",
           RFS_OPTION_FIELD(robust_edges),
           {.doc = "The robust loss on every relative edge too (off: only "
                   "on the edges and priors marked robust)."});
}

// When each solver stops.
void AddStopping(OptionSchema<PoseGraphOptions>& s) {
  s.Add("max_iterations",
        RFS_OPTION_FIELD(max_iterations),
        {.min = 1,
         .max = 100000,
         .doc = "Levenberg-Marquardt iterations at most; poor starts need "
                "hundreds, the chordal one a handful."})
      .Add("function_tolerance",
           RFS_OPTION_FIELD(function_tolerance),
           {.min = 0,
            .max = 1,
            .doc = "Ceres stops when the cost falls by less than this share "
                   "in a step."})
      .Add("gradient_tolerance",
           RFS_OPTION_FIELD(gradient_tolerance),
           {.min = 0, .max = 1, .doc = "Ceres's gradient tolerance."})
      .Add("parameter_tolerance",
           RFS_OPTION_FIELD(parameter_tolerance),
           {.min = 0, .max = 1, .doc = "Ceres's step size tolerance."})
      .Add("num_threads",
           RFS_OPTION_FIELD(num_threads),
           {.min = 1,
            .max = 64,
            .doc = "Threads of Ceres's evaluation and linear algebra; the "
                   "result does not depend on it."})
      .Add("sgd_iterations",
           RFS_OPTION_FIELD(sgd_iterations),
           {.min = 1,
            .max = 100000,
            .doc = "SGD sweeps over all constraints (TORO: 100)."});
}

}  // namespace

const OptionSchema<PoseGraphOptions>& PoseGraphOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<PoseGraphOptions>();
    AddProblem(*s);
    AddStopping(*s);
    return s;
  }();
  return *schema;
}

Status PoseGraphOptions::Validate() const {
  return Schema().Validate(*this, "PoseGraphOptions");
}

}  // namespace rfs::slam
