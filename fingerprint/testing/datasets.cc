#include "fingerprint/testing/datasets.h"

#include <cmath>
#include <map>

#include "ingest/importers/fingerprint_dataset.h"
#include "ingest/importers/uji_lib.h"

namespace rfs::fingerprint::testing {

StatusOr<std::vector<DatasetSetData>> LoadUjiLib(
    const std::filesystem::path& uji_dir,
    const std::filesystem::path& work_dir,
    std::string* import_summary) {
  const std::filesystem::path out = work_dir / "uji-lib";
  RFS_ASSIGN_OR_RETURN(ingest::FingerprintImportSummary summary,
                       ingest::ImportUjiLib(uji_dir, out));
  if (import_summary != nullptr) *import_summary = summary.ToString();
  RFS_ASSIGN_OR_RETURN(ingest::FingerprintDataset dataset,
                       ingest::ReadFingerprintDataset(out));
  std::vector<DatasetSetData> sets;
  for (const ingest::DatasetSet& set : dataset.sets) {
    DatasetSetData data;
    data.name = set.name;
    std::map<int64_t, size_t> window_index;

    for (const ingest::DatasetScan& s : set.scans) {
      ReferenceScan r;
      r.scan = s.scan;
      r.position_m = Eigen::Vector2d(s.x_m, s.y_m);
      r.building = std::to_string(s.building);
      r.floor = s.floor;
      r.passage = s.visit;
      auto [it, inserted] =
          window_index.insert({s.window, data.windows.size()});
      if (inserted) {
        LabelledQuery q;
        q.position_m = r.position_m;
        q.building = r.building;
        q.floor = r.floor;
        q.device = s.device;
        q.label = set.name + " window " + std::to_string(s.window);
        data.windows.push_back(std::move(q));
      }
      data.windows[it->second].scans.push_back(s.scan);
      data.scans.push_back(std::move(r));
    }
    sets.push_back(std::move(data));
  }
  return sets;
}

std::vector<ReferenceScan> ScansOf(const std::vector<DatasetSetData>& sets,
                                   const std::string& patterns) {
  std::vector<ReferenceScan> out;
  for (const DatasetSetData& s : sets) {
    if (!ingest::SetNameMatches(patterns, s.name)) continue;
    out.insert(out.end(), s.scans.begin(), s.scans.end());
  }
  return out;
}

std::vector<LabelledQuery> WindowsOf(const std::vector<DatasetSetData>& sets,
                                     const std::string& patterns) {
  std::vector<LabelledQuery> out;
  for (const DatasetSetData& s : sets) {
    if (!ingest::SetNameMatches(patterns, s.name)) continue;
    out.insert(out.end(), s.windows.begin(), s.windows.end());
  }
  return out;
}

std::vector<EvaluationOptions::ReferencePoint> ReferencePointsOf(
    const std::vector<LabelledQuery>& queries) {
  std::vector<EvaluationOptions::ReferencePoint> out;
  for (const LabelledQuery& q : queries) {
    bool seen = false;
    for (const auto& p : out) {
      seen = seen || (p.floor == q.floor && p.building == q.building &&
                      (p.position_m - q.position_m).norm() < 1e-6);
    }
    if (!seen) out.push_back({q.position_m, q.building, q.floor});
  }
  return out;
}

std::vector<LabelledQuery> ThroughPhone(std::vector<LabelledQuery> queries,
                                        const sim::PhoneModel& phone) {
  for (LabelledQuery& q : queries) {
    for (WifiScan& scan : q.scans) {
      std::erase_if(scan.readings, [&](WifiReading& r) {
        r.rssi_dbm =
            std::round(-60 + phone.gain * (r.rssi_dbm + 60) + phone.offset_db);
        return r.rssi_dbm < phone.detection_threshold_dbm;
      });
    }
    std::erase_if(q.scans,
                  [](const WifiScan& s) { return s.readings.empty(); });
  }
  std::erase_if(queries,
                [](const LabelledQuery& q) { return q.scans.empty(); });
  return queries;
}

std::vector<LabelledQuery> OneScanEach(
    const std::vector<LabelledQuery>& windows) {
  std::vector<LabelledQuery> out;
  for (const LabelledQuery& q : windows) {
    if (q.scans.empty()) continue;
    if (!out.empty() && out.back().scans[0].t == q.scans[0].t) continue;
    LabelledQuery one = q;
    one.scans.resize(1);
    out.push_back(std::move(one));
  }
  return out;
}

std::vector<LabelledQuery> SingleScans(
    const std::vector<LabelledQuery>& queries) {
  std::vector<LabelledQuery> out;
  for (const LabelledQuery& q : queries) {
    for (size_t i = 0; i < q.scans.size(); ++i) {
      LabelledQuery one = q;
      one.scans = {q.scans[i]};
      one.label = q.label + " scan " + std::to_string(i);
      out.push_back(std::move(one));
    }
  }
  return out;
}

}  // namespace rfs::fingerprint::testing
