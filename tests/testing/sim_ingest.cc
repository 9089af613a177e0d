#include "tests/testing/sim_ingest.h"

#include "sim/rgbd_renderer.h"
#include "tests/testing/run_command.h"

namespace rfs::testing {

sim::SimulationOptions SmallOfficeSurvey(double duration_s,
                                         double frame_rate_hz) {
  sim::SimulationOptions o;
  o.world = "office";
  o.duration_s = duration_s;
  o.frame_rate_hz = frame_rate_hz;
  o.rgbd.rgb = sim::ScaleCamera(o.rgbd.rgb, 160, 120);
  o.rgbd.depth = sim::ScaleCamera(o.rgbd.depth, 160, 120);
  o.rgbd.wall_texels_per_m = 40;
  return o;
}

StatusOr<sim::SimulationSummary> SimulateAndIngest(
    const sim::SimulationOptions& options,
    const std::filesystem::path& bundle,
    const std::filesystem::path& data) {
  RFS_ASSIGN_OR_RETURN(const sim::SimulationResult simulated,
                       sim::Simulate(options, bundle));
  const CommandResult r = RunCommand({RfsurveyBinary().string(),
                                      "ingest",
                                      bundle.string(),
                                      "--data",
                                      data.string()});
  if (r.exit_code != 0) {
    return InternalError(
        "rfsurvey ingest exited " + std::to_string(r.exit_code) + ": " + r.err,
        bundle.string());
  }
  return simulated.summary;
}

}  // namespace rfs::testing
