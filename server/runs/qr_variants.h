#ifndef RFS_SERVER_RUNS_QR_VARIANTS_H_
#define RFS_SERVER_RUNS_QR_VARIANTS_H_

#include "server/runs/run_job.h"

namespace rfs::server::runs {

// The `<base>+qr` variant of a base variant (paper section III-E, Fig.
// 3c/d): the base's map-frame trajectory re-optimised in a pose graph with
// the QR landmark sightings of the survey's frames as absolute factors
// (slam/pose_graph/qr_registration.h), stored as a new run in the `building`
// frame (and its map frame).
//
// The trajectory comes from the run named by the option `source_run` (the
// run links to it), or, when that is 0, from the base variant run in-process
// with the same options and seed. Its options are the base's, `source_run`,
// and the QR stage's under `qr.` (schedule, pose, registration).
//
// Summary: sightings found, used, rejected by the robust loss, and why the
// others were not used (text that is no landmark is a warning), per-landmark
// residuals after the solve, the solver's summary. Artifacts: `graph.g2o`
// (the optimised pose graph). Errors: FailedPrecondition when the survey has
// no RGB-D sensor or no sighting is usable; the base's and the solver's.
VariantDefinition MakeQrVariant(const VariantDefinition& base);

}  // namespace rfs::server::runs

#endif  // RFS_SERVER_RUNS_QR_VARIANTS_H_
