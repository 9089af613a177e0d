#ifndef RFS_FINGERPRINT_TRACKER_H_
#define RFS_FINGERPRINT_TRACKER_H_

#include <optional>
#include <vector>

#include "core/options.h"
#include "core/records.h"
#include "core/status.h"
#include "core/time.h"
#include "fingerprint/localizer.h"

namespace rfs::fingerprint {

// Tracking mode: successive query windows of one device smoothed over time,
// the paper's "smoothing over time and trajectories". A forward filter over
// the map's sites (a hidden Markov model whose states are the sites): the
// belief after the previous window is carried through a Gaussian motion
// kernel over the distance between sites of one building and floor (a
// change of floor or building is left to the reset share below), then
// multiplied by the method's
// kernel weights for the new window (KL: exp(-D / sigma); Horus: the
// likelihood). The answer is Localizer::Estimate on the posterior.
struct TrackerOptions {
  Method method = Method::kKl;
  // Std of the motion between windows dt apart: speed_mps * dt +
  // min_motion_m. Raising the speed trusts the past less (a walking person
  // 1.2 m/s; the robot drives 0.23 m/s).
  double speed_mps = 1.5;
  double min_motion_m = 1.0;
  // Share of the belief spread back over every site at each step, so that a
  // wrong lock is left as soon as the windows say so. Raising it forgets
  // faster.
  double reset_fraction = 0.02;
  // Sites whose belief is below this fraction of the largest are not
  // propagated (cost; they stay reachable through reset_fraction).
  double prune_fraction = 1e-6;
  // The window's log weights are divided by this before they are multiplied
  // into the belief. A window's kernel weights are made to pick a place on
  // their own (KL: sigma = 3 nats); tempered, they leave the motion model a
  // say. 1 trusts each window as the localiser does; raising it smooths more.
  double temperature = 1.0;

  // The options' one description (fingerprint/localizer_options.cc).
  static const OptionSchema<TrackerOptions>& Schema();
  // InvalidArgument naming the field ("reset_fraction").
  Status Validate() const;
};

// Not thread-safe (it holds the belief); the localiser it uses is shared.
class Tracker {
 public:
  // InvalidArgument for bad options.
  static StatusOr<Tracker> Create(Localizer localizer,
                                  const TrackerOptions& options = {});

  // Adds the next window (its time is its latest scan's; `locate` as for
  // Localizer::Score, a device's correction) and returns the smoothed
  // estimate. Errors as Localizer::Locate, and InvalidArgument for
  // a window older than the previous one; the belief is kept on error.
  StatusOr<Location> Update(const std::vector<WifiScan>& window,
                            const LocateOptions& locate = {});

  // Forgets the track (the next window starts afresh).
  void Reset();

 private:
  Tracker(Localizer localizer, const TrackerOptions& options)
      : localizer_(std::move(localizer)), options_(options) {}

  Localizer localizer_;
  TrackerOptions options_;
  std::vector<double> log_belief_;  // Per site, max 0; empty before a window.
  std::optional<Time> last_t_;
};

}  // namespace rfs::fingerprint

#endif  // RFS_FINGERPRINT_TRACKER_H_
