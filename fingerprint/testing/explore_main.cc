// Development tool (not built by default): UJI protocols with options from the
// environment.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/testing/test_env.h"
#include "fingerprint/evaluation.h"
#include "fingerprint/localizer.h"
#include "fingerprint/map_builder.h"
#include "fingerprint/testing/datasets.h"

using namespace rfs::fingerprint;
namespace ft = rfs::fingerprint::testing;

double Env(const char* name, double def) {
  const char* v = std::getenv(name);
  return v ? std::atof(v) : def;
}

int main(int argc, char** argv) {
  rfs::testing::TempDir tmp;
  const auto dir = rfs::testing::FindDataset("wifi-uji-lib");
  if (dir.empty()) {
    std::printf("wifi-uji-lib not found under %s\n",
                rfs::testing::DataDir().c_str());
    return 1;
  }
  auto sets = ft::LoadUjiLib(dir, tmp.path());
  if (!sets.ok()) {
    std::printf("%s\n", sets.status().ToString().c_str());
    return 1;
  }
  if (Env("PASSAGE", 1) == 0)
    for (auto& set : *sets)
      for (auto& sc : set.scans) sc.passage = 0;
  LocalizerOptions o;
  o.kl.smoothing.not_heard_prior = Env("NHP", o.kl.smoothing.not_heard_prior);
  o.kl.smoothing.heard_prior = Env("HP", o.kl.smoothing.heard_prior);
  o.kl.smoothing.kde_bandwidth_db = Env("BW", o.kl.smoothing.kde_bandwidth_db);
  o.kl.smoothing.floor_fraction = Env("FF", o.kl.smoothing.floor_fraction);
  o.kl.kernel_sigma = Env("SIGMA", o.kl.kernel_sigma);
  o.kl.k = (int)Env("K", o.kl.k);
  o.kl.site_only_weight = Env("WS", o.kl.site_only_weight);
  o.kl.query_only_weight = Env("WQ", o.kl.query_only_weight);
  o.kl.max_ap_divergence = Env("CAP", 0);
  o.kl.divergence = (Divergence)(int)Env("DIV", 0);
  o.kl.one_sided = (OneSidedAps)(int)Env("ONE", 0);
  o.kl.site_only_cap = Env("SOCAP", o.kl.site_only_cap);
  o.knn.k = (int)Env("KNNK", o.knn.k);
  o.horus.min_std_db = Env("HSTD", o.horus.min_std_db);
  o.horus.model = (HorusModel)(int)Env("HM", 0);
  o.horus.unheard_density_per_db = Env("HEPS", o.horus.unheard_density_per_db);
  o.horus.k = (int)Env("HK", o.horus.k);
  o.sorensen.k = (int)Env("SK", o.sorensen.k);
  ReferenceMapOptions ro;
  ro.histogram.bin_width_db = Env("BIN", 2.0);
  std::string which = argc > 1 ? argv[1] : "ab";
  EvaluationOptions eo;
  eo.reference_points = ft::ReferencePointsOf(ft::WindowsOf(*sets, "*"));
  if (const char* m = std::getenv("METHODS")) {
    eo.methods.clear();
    std::string s = m;
    size_t st = 0;
    while (st < s.size()) {
      size_t c = s.find(',', st);
      if (c == std::string::npos) c = s.size();
      eo.methods.push_back(*ParseMethod(s.substr(st, c - st)));
      st = c + 1;
    }
  }
  struct P {
    char key;
    const char* name;
    const char* train;
    const char* query;
    bool loo;
  };
  const P protos[] = {{'x', "X", "trn0[1-5]*", "trn0[6-9]*,trn10*", false},
                      {'y', "Y", "trn0*,trn10*", "trn0*,trn10*", true},
                      {'a', "A", "trn0*,trn10*", "trn1[1-5]*", false},
                      {'b', "B", "*", "*", true}};
  for (const P& p : protos) {
    if (which.find(p.key) == std::string::npos) continue;
    // REMOVE_MAP=1 drops the same APs from the fingerprints too: the
    // information floor of REMOVE=1 (no treatment of the missing APs can do
    // better than a map that never had them).
    auto train_scans = ft::ScansOf(*sets, p.train);
    if (Env("REMOVE_MAP", 0) > 0)
      for (auto& sc : train_scans)
        std::erase_if(sc.scan.readings, [](const rfs::WifiReading& r) {
          return r.bssid.bits() % 3 == (uint64_t)Env("PHASE", 0);
        });
    auto map = BuildReferenceMap(train_scans, ro);
    auto loc = Localizer::Create(map->map, o);
    if (!loc.ok()) {
      std::printf("%s\n", loc.status().ToString().c_str());
      return 1;
    }
    auto q = ft::WindowsOf(*sets, p.query);
    if (which.find('s') != std::string::npos) q = ft::SingleScans(q);
    if (Env("REMOVE", 0) > 0)
      for (auto& w : q)
        for (auto& sc : w.scans)
          std::erase_if(sc.readings, [](const rfs::WifiReading& r) {
            return r.bssid.bits() % 3 == (uint64_t)Env("PHASE", 0);
          });
    EvaluationOptions e2 = eo;
    e2.leave_one_out = p.loo;
    auto t0 = std::chrono::steady_clock::now();
    auto ev = EvaluateQueries(*loc, q, e2);
    std::printf(
        "%s (%zu queries, %.2f s)\n%s",
        p.name,
        q.size(),
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
            .count(),
        ev->ToString().c_str());
  }
}
