#ifndef RFS_SERVER_RUNS_SURVEY_INPUTS_H_
#define RFS_SERVER_RUNS_SURVEY_INPUTS_H_

#include <vector>

#include "core/ids.h"
#include "core/records.h"
#include "core/status.h"
#include "ingest/manifest.h"
#include "slam/variant.h"
#include "storage/database.h"
#include "storage/frame_store.h"
#include "storage/survey_store.h"

namespace rfs::server::runs {

// A stored survey's streams as the SLAM algorithms take them: the small
// streams in memory, the frames as references into the frame store (a
// 20-minute survey at 5 Hz holds 6,000 frame pairs, a few GB decoded, so
// variants load them one at a time).
struct SurveyInputs {
  storage::SurveyRecord survey;
  ingest::Manifest manifest;
  // Every stream of the stream table (core/streams.h), as stored.
  storage::StreamRecords<streams::BuiltinStreams> records;
  std::vector<storage::StoredLandmark> landmarks;

  const std::vector<GroundTruthPose>& ground_truth() const {
    return records.Of<streams::GroundTruth>();
  }
};

// kNotFound for an unknown survey; kDataLoss when its stored manifest no
// longer parses.
StatusOr<SurveyInputs> LoadSurveyInputs(storage::Database& db,
                                        const SurveyId& id);

// The survey's record, manifest and ground truth, without its other streams
// what a run's metrics need. Errors as LoadSurveyInputs.
StatusOr<SurveyInputs> LoadSurveyHeader(storage::Database& db,
                                        const SurveyId& id);

// The survey as a variant reads it: the sensors of `header` (LoadSurveyHeader)
// and only the streams `streams` names, read from the store (the others stay
// empty, so a variant sees only what it declared); its images come from
// `frames`, which must outlive the result.
StatusOr<slam::SurveyData> LoadSurveyData(storage::Database& db,
                                          const SurveyInputs& header,
                                          const slam::VariantInputs& inputs,
                                          storage::FrameStore& frames);

}  // namespace rfs::server::runs

#endif  // RFS_SERVER_RUNS_SURVEY_INPUTS_H_
