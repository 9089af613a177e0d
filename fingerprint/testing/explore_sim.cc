// Development tool (built with -DRFS_FINGERPRINT_EXPLORE=ON): the simulated
// survey and next-day walk of simulated_survey_test.cc with localiser
// options from the environment (K, SIGMA, QWIN, QSTEP, COVER, ...).
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "core/testing/test_env.h"
#include "fingerprint/evaluation.h"
#include "fingerprint/localizer.h"
#include "fingerprint/map_builder.h"
#include "fingerprint/testing/sim_survey.h"
#include "sim/world.h"

using namespace rfs::fingerprint;
double Env(const char* name, double def) {
  const char* v = std::getenv(name);
  return v ? std::atof(v) : def;
}

int main() {
  rfs::testing::TempDir tmp;
  auto t0 = std::chrono::steady_clock::now();
  rfs::sim::SimulationOptions so;
  so.duration_s = Env("DUR", 600);
  so.seed = 1;
  so.environment_seed = 7;
  auto survey = rfs::fingerprint::testing::SimulateSurvey(so, tmp.path());
  if (!survey.ok()) {
    std::printf("%s\n", survey.status().ToString().c_str());
    return 1;
  }
  rfs::sim::SimulationOptions wo = so;
  wo.kind = rfs::sim::SurveyKind::kNextDayWalk;
  wo.seed = static_cast<uint64_t>(Env("WALK", 2));
  wo.duration_s = 600;
  auto walk = rfs::fingerprint::testing::SimulateSurvey(wo, tmp.path());
  std::printf(
      "sim %.1f s, survey %zu scans %.1f m, walk %zu scans\n",
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count(),
      survey->scans.size(),
      survey->summary.distance_m,
      walk->scans.size());
  MapBuilderOptions mo;
  mo.floor = 3;
  mo.window_s = Env("WIN", mo.window_s);
  mo.site_spacing_m = Env("SPACING", mo.site_spacing_m);
  auto map = BuildFingerprintMap(survey->truth, survey->scans, mo);
  std::printf("%s\n", map->summary.ToString().c_str());
  LocalizerOptions o;
  o.kl.k = (int)Env("K", o.kl.k);
  o.kl.kernel_sigma = Env("SIGMA", o.kl.kernel_sigma);
  o.kl.site_only_cap = Env("SOCAP", o.kl.site_only_cap);
  o.sorensen.k = (int)Env("SK", o.sorensen.k);
  if (Env("QBW", -1) >= 0) {
    SmoothingOptions q = o.kl.smoothing;
    q.kde_bandwidth_db = Env("QBW", q.kde_bandwidth_db);
    q.not_heard_prior = Env("QNHP", q.not_heard_prior);
    q.heard_prior = Env("QHP", q.heard_prior);
    o.kl.single_scan_smoothing = q;
  }
  auto loc = Localizer::Create(map->map, o);
  auto world = rfs::sim::MakeWorld("office");
  auto all = rfs::fingerprint::testing::WalkQueries(
      *walk, Env("QWIN", 3), Env("QSTEP", 2));
  std::vector<LabelledQuery> q;
  for (auto& x : all) {
    bool open = false;
    for (auto& r : world->open_spaces) open = open || r.Contains(x.position_m);
    if (!open && rfs::fingerprint::testing::DistanceToPath(
                     survey->truth, x.position_m) < Env("COVER", 1.5))
      q.push_back(x);
  }
  if (Env("REMOVE", 0) > 0)
    for (auto& w : q)
      for (auto& sc : w.scans)
        std::erase_if(sc.readings, [](const rfs::WifiReading& r) {
          return r.bssid.bits() % 3 == (uint64_t)Env("PHASE", 0);
        });
  EvaluationOptions eo;
  eo.exact_radius_m = 0.5;
  auto ev = EvaluateQueries(*loc, q, eo);
  std::printf("%zu of %zu walk windows in surveyed corridors\n%s",
              q.size(),
              all.size(),
              ev->ToString().c_str());
}
