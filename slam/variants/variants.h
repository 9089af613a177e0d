#ifndef RFS_SLAM_VARIANTS_VARIANTS_H_
#define RFS_SLAM_VARIANTS_VARIANTS_H_

#include "slam/variant.h"

namespace rfs::slam {

// The built-in variants (BuiltInVariants() holds them).

// `more` and the streams a wheel odometry may come from (the front encoder
// with the motor commands, a pose stream, two wheel encoders).
VariantInputs WithOdometryStreams(VariantInputs more);

// `odometry`: dead reckoning from the first odometry the survey has;
// `odometry+bearing`: the paper's online stage (Fig. 3b); `groundtruth`: the
// survey's own ground truth as a run, for reference maps and comparisons.
Variant OdometryVariant();
Variant OdometryBearingVariant();
Variant GroundTruthVariant();

// `rgbd`: RGB-D odometry against keyframes with the wheel odometry as the
// fallback of a failed step (TrackRgbd). Each pose's source is "rgbd",
// "odometry-fallback" or "unestimated" (vision failed and there was no
// odometry); the summary has the per-stage timings, the share of failed
// steps and their reasons; its fused model is kRgbdModelArtifact.
Variant RgbdVariant();

// `dpslam` (paper section III-D) and `graph` (Cartographer's submap graph
// SLAM): on the survey's depth horizon scans or laser scans, with another
// variant's trajectory as their motion input (odometry+bearing by default).
Variant DpSlamVariant();
Variant GraphVariant();

// The `<base>+qr` variant of a base variant (paper section III-E, Fig.
// 3c/d): the base's map-frame trajectory re-optimised in a pose graph with
// the QR landmark sightings of the survey's frames as absolute factors
// (slam/pose_graph/qr_registration.h), in the `building` frame (and its map
// frame).
//
// The trajectory comes from the run named by the option `source_run`
// (VariantInput::source_map_poses), or, when that is 0, from the base
// variant run first with the same options and seed. Its options are the
// base's, then `source_run` and the QR stage's under `qr.`.
//
// Summary: sightings found, used, rejected by the robust loss, and why the
// others were not used (text that is no landmark is a warning), per-landmark
// residuals after the solve, the solver's summary. Artifacts: `graph.g2o`
// (the optimised pose graph). Errors: FailedPrecondition when the survey has
// no RGB-D sensor or no sighting is usable; the base's and the solver's.
Variant MakeQrVariant(const Variant& base);

}  // namespace rfs::slam

#endif  // RFS_SLAM_VARIANTS_VARIANTS_H_
