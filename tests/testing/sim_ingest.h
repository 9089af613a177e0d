#ifndef RFS_TESTS_TESTING_SIM_INGEST_H_
#define RFS_TESTS_TESTING_SIM_INGEST_H_

#include <filesystem>
#include <string>

#include "core/status.h"
#include "sim/simulator.h"

namespace rfs::testing {

// The paper's office floor with small frames (160 x 120, walls at 40 texels a
// metre): the cheapest survey the variants still track.
sim::SimulationOptions SmallOfficeSurvey(double duration_s,
                                         double frame_rate_hz);

// Simulates `options` into `bundle`, then ingests it into the data directory
// `data` with the binary, as a user would; returns the simulation's summary
// (its survey_id names the survey). Errors carry the binary's standard error.
StatusOr<sim::SimulationSummary> SimulateAndIngest(
    const sim::SimulationOptions& options,
    const std::filesystem::path& bundle,
    const std::filesystem::path& data);

}  // namespace rfs::testing

#endif  // RFS_TESTS_TESTING_SIM_INGEST_H_
