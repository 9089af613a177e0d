#ifndef RFS_CORE_PROGRESS_H_
#define RFS_CORE_PROGRESS_H_

#include <functional>
#include <string>
#include <string_view>
#include <utility>

namespace rfs {

// The one hook every long algorithm takes: it reports how far it got and
// learns whether to stop. Both callbacks are called from the algorithm's
// calling thread; either may be empty.
struct RunHooks {
  // Fraction done in [0, 1] and the stage's name ("dpslam", "tracking").
  std::function<void(double fraction, std::string_view stage)> progress;
  // Polled between steps; true stops the run with a Cancelled error.
  std::function<bool()> cancelled;

  void Report(double fraction, std::string_view stage) const {
    if (progress) progress(fraction, stage);
  }
  bool Cancelled() const { return cancelled && cancelled(); }

  // The same hooks with the callee's [0, 1] mapped onto [from, to] of this
  // run's, its stages named `prefix` + stage: a step of a larger run.
  RunHooks Within(double from, double to, std::string prefix = {}) const {
    RunHooks out;
    out.cancelled = cancelled;
    if (progress) {
      out.progress = [p = progress, from, to, prefix = std::move(prefix)](
                         double f, std::string_view stage) {
        p(from + (to - from) * f,
          prefix.empty() ? std::string(stage) : prefix + std::string(stage));
      };
    }
    return out;
  }
};

}  // namespace rfs

#endif  // RFS_CORE_PROGRESS_H_
