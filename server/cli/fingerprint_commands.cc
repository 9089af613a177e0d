// rfsurvey commands of the fingerprint maps (issue 10): importers of public
// WiFi fingerprint datasets, and the localisation evaluation of every method
// side by side.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "fingerprint/evaluation.h"
#include "fingerprint/localizer.h"
#include "fingerprint/map_builder.h"
#include "ingest/importers/uji_lib.h"
#include "ingest/importers/ujiindoorloc.h"
#include "server/cli/app.h"
#include "server/cli/commands.h"
#include "server/cli/fingerprint_io.h"

namespace rfs::cli {
namespace {

namespace fp = ::rfs::fingerprint;

int Report(const StatusOr<ingest::FingerprintImportSummary>& summary) {
  if (!summary.ok()) return ReportError(summary.status());
  std::printf("%s\n", summary->ToString().c_str());
  return kExitOk;
}

Status WriteBytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return IoError("cannot open for writing", path);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) return IoError("write failed", path);
  return Status::Ok();
}

struct LocateArgs {
  std::string dataset;
  std::string train = "trn*";
  std::string queries = "tst*";
  bool leave_one_out = false;
  bool single_scans = false;
  bool pool_visits = false;
  std::string methods = "kl,knn,wknn,horus";
  std::string plot;
  double kl_sigma = fp::KlOptions().kernel_sigma;
  int kl_k = fp::KlOptions().k;
  int knn_k = fp::KnnOptions().k;
};

StatusOr<std::vector<fp::Method>> ParseMethods(const std::string& text) {
  std::vector<fp::Method> out;
  size_t start = 0;
  while (start <= text.size()) {
    size_t comma = text.find(',', start);
    if (comma == std::string::npos) comma = text.size();
    const std::string name = text.substr(start, comma - start);
    if (!name.empty()) {
      StatusOr<fp::Method> m = fp::ParseMethod(name);
      if (!m.ok()) return m.status().WithContext("--methods");
      out.push_back(*m);
    }
    start = comma + 1;
  }
  if (out.empty()) return InvalidArgumentError("no method", "--methods");
  return out;
}

int RunLocate(const LocateArgs& args) {
  auto methods = ParseMethods(args.methods);
  if (!methods.ok()) return ReportError(methods.status());
  LocateDatasetOptions load;
  load.train_patterns = args.train;
  load.query_patterns = args.queries;
  load.pool_visits = args.pool_visits;
  load.single_scans = args.single_scans;
  auto data = LoadLocateDataset(args.dataset, load);
  if (!data.ok()) return ReportError(data.status().WithContext(args.dataset));
  for (const std::string& t : data->train_sets) {
    for (const std::string& q : data->query_sets) {
      if (t == q && !args.leave_one_out) {
        std::fprintf(stderr,
                     "rfsurvey: warning: set %s both trains and queries; the "
                     "figures are optimistic (--leave-one-out holds each "
                     "point out)\n",
                     t.c_str());
      }
    }
  }
  auto map = fp::BuildReferenceMap(data->reference);
  if (!map.ok()) return ReportError(map.status());
  fp::LocalizerOptions options;
  options.kl.kernel_sigma = args.kl_sigma;
  options.kl.k = args.kl_k;
  options.knn.k = args.knn_k;
  auto localizer = fp::Localizer::Create(std::move(map->map), options);
  if (!localizer.ok()) return ReportError(localizer.status());
  fp::EvaluationOptions eval_options;
  eval_options.methods = *methods;
  eval_options.reference_points = data->points;
  eval_options.leave_one_out = args.leave_one_out;
  auto eval = fp::EvaluateQueries(*localizer, data->queries, eval_options);
  if (!eval.ok()) return ReportError(eval.status());
  std::string train, query;
  for (const auto& s : data->train_sets)
    train += (train.empty() ? "" : ",") + s;
  for (const auto& s : data->query_sets)
    query += (query.empty() ? "" : ",") + s;
  std::printf("train %s: %zu scans, %zu sites, %zu access points\n",
              train.c_str(),
              data->reference.size(),
              localizer->map().sites.size(),
              localizer->map().access_points.size());
  std::printf("queries %s: %zu %s%s\n",
              query.c_str(),
              data->queries.size(),
              args.single_scans ? "single scans" : "windows",
              args.leave_one_out ? ", each without its own point's sites" : "");
  std::printf("%s", eval->ToString().c_str());
  if (!args.plot.empty()) {
    std::vector<std::pair<std::string, std::vector<double>>> curves;
    for (const fp::MethodResult& r : eval->methods)
      curves.push_back({std::string(fp::MethodName(r.method)), r.errors_m});
    auto png =
        PlotErrorCdfPng(curves,
                        "localisation error cdf, " +
                            std::to_string(data->queries.size()) + " queries");
    if (!png.ok()) return ReportError(png.status());
    const Status written = WriteBytes(args.plot, *png);
    if (!written.ok()) return ReportError(written);
    std::fprintf(stderr, "wrote %s\n", args.plot.c_str());
  }
  return kExitOk;
}

}  // namespace

void RegisterFingerprintCommands(CommandRegistry& registry) {
  CLI::App* import = registry.FindGroup("import");
  if (import == nullptr) {
    import = registry.AddGroup("import",
                               "Turn a public dataset into rfsurvey's formats");
  }
  {
    auto dir = std::make_shared<std::string>();
    auto out = std::make_shared<std::string>();
    auto options = std::make_shared<ingest::UjiLibImportOptions>();
    auto drop = std::make_shared<bool>(false);
    CLI::App* c = registry.Add(
        import,
        "uji-lib",
        "Import the UJI long-term WiFi fingerprinting dataset "
        "(db/MM/{trn,tst}NN{rss,crd,tms,ids}.csv[.gz]) into a fingerprint "
        "dataset directory",
        [dir, out, options, drop] {
          ingest::UjiLibImportOptions o = *options;
          o.correct_bad_floors = !*drop;
          return Report(ingest::ImportUjiLib(*dir, *out, o));
        });
    c->add_option(
         "input", *dir, "The dataset folder (with db/), db/ or a month")
        ->required();
    c->add_option(
         "-o,--output", *out, "The fingerprint dataset directory to write")
        ->required();
    c->add_option("--month",
                  options->months,
                  "Month folder to import (repeatable; default every one)");
    c->add_option("--floors",
                  options->floors,
                  "The floors that exist (default: inferred, a floor of one "
                  "set only is not one)")
        ->delimiter(',');
    c->add_flag("--drop-bad-floors",
                *drop,
                "Drop blocks on a floor that does not exist instead of moving "
                "them to where the other sets put their point");
    c->add_option("--window-gap",
                  options->window_gap_s,
                  "Largest gap within one visit, seconds (default 10)");
  }
  {
    auto inputs = std::make_shared<std::vector<std::string>>();
    auto out = std::make_shared<std::string>();
    auto options = std::make_shared<ingest::UjiIndoorLocImportOptions>();
    CLI::App* c = registry.Add(
        import,
        "ujiindoorloc",
        "Import UJIIndoorLoc CSV files (trainingData.csv -> set trn, "
        "validationData.csv -> set tst) into a fingerprint dataset directory",
        [inputs, out, options] {
          std::vector<std::filesystem::path> paths(inputs->begin(),
                                                   inputs->end());
          return Report(ingest::ImportUjiIndoorLoc(paths, *out, *options));
        });
    c->add_option("input", *inputs, "CSV files, or a folder with both")
        ->required();
    c->add_option(
         "-o,--output", *out, "The fingerprint dataset directory to write")
        ->required();
    c->add_option("--window-gap",
                  options->window_gap_s,
                  "Group consecutive rows of one place, user and phone at most "
                  "this many seconds apart into one query window (default 0: "
                  "single scans)");
  }
  CLI::App* eval = registry.FindGroup("eval");
  if (eval == nullptr) eval = registry.AddGroup("eval", "Evaluate results");
  {
    auto args = std::make_shared<LocateArgs>();
    CLI::App* c = registry.Add(
        eval,
        "locate",
        "Localisation error of every method (KL divergence, kNN, weighted "
        "kNN, Horus) on a fingerprint dataset: fingerprints from the "
        "training sets, queries from the others",
        [args] { return RunLocate(*args); });
    c->add_option("--dataset",
                  args->dataset,
                  "A fingerprint dataset directory (rfsurvey import uji-lib / "
                  "ujiindoorloc)")
        ->required();
    c->add_option("--train",
                  args->train,
                  "Sets that make the fingerprints: comma-separated shell "
                  "patterns (default 'trn*')");
    c->add_option("--queries",
                  args->queries,
                  "Sets whose windows are the queries (default 'tst*')");
    c->add_flag("--leave-one-out",
                args->leave_one_out,
                "Answer each query without the sites of its own point");
    c->add_flag("--single-scans",
                args->single_scans,
                "Each scan of a window is its own query");
    c->add_flag("--pool-visits",
                args->pool_visits,
                "One site per point instead of one per point and visit");
    c->add_option("--methods",
                  args->methods,
                  "Comma-separated: kl, knn, wknn, horus (default all)");
    c->add_option(
        "--kl-sigma", args->kl_sigma, "KL kernel width, nats (default 3)");
    c->add_option(
        "--kl-k", args->kl_k, "Places in KL's regression (default 3)");
    c->add_option("--knn-k", args->knn_k, "Neighbours of kNN (default 3)");
    c->add_option("--plot", args->plot, "Write the error CDFs to this PNG");
  }
}

}  // namespace rfs::cli
