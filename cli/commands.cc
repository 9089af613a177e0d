#include "cli/commands.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string_view>

#include "cli/app.h"

namespace rfs::cli {

CLI::App* CommandRegistry::Add(CLI::App* parent,
                               const std::string& name,
                               const std::string& description,
                               std::function<int()> run) {
  CLI::App* command =
      (parent != nullptr ? parent : &app_)->add_subcommand(name, description);
  entries_.push_back({command, std::move(run)});
  return command;
}

CLI::App* CommandRegistry::AddReading(CLI::App* parent,
                                      const std::string& name,
                                      const std::string& description,
                                      std::function<int(CLI::App&)> run) {
  CLI::App* command =
      (parent != nullptr ? parent : &app_)->add_subcommand(name, description);
  entries_.push_back(
      {command, [command, run = std::move(run)] { return run(*command); }});
  return command;
}

CLI::App* CommandRegistry::AddGroup(const std::string& name,
                                    const std::string& description) {
  CLI::App* group = app_.add_subcommand(name, description);
  group->require_subcommand(0, 1);
  return group;
}

CLI::App* CommandRegistry::FindGroup(const std::string& name) {
  for (CLI::App* sub : app_.get_subcommands([](CLI::App*) { return true; })) {
    if (sub->get_name() == name) return sub;
  }
  return nullptr;
}

int CommandRegistry::RunSelected() {
  for (const Entry& e : entries_) {
    if (e.command->parsed()) return e.run();
  }
  // A group given without one of its subcommands.
  for (CLI::App* sub : app_.get_subcommands()) {
    std::fprintf(stderr, "%s", sub->help().c_str());
    return kExitUsage;
  }
  return kExitUsage;
}

int ReportError(const Status& status) {
  std::string line = std::string(StatusCodeName(status.code())) + ": ";
  if (!status.context().empty()) line += status.context() + ": ";
  line += status.message();
  std::fprintf(stderr, "rfsurvey: error: %s\n", line.c_str());
  return ExitCodeFor(status);
}

namespace {

Status WriteFile(const std::string& path, std::string_view data) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return IoError("cannot open for writing", path);
  out.write(data.data(), static_cast<std::streamsize>(data.size()));
  out.close();
  if (!out) return IoError("write failed", path);
  return Status::Ok();
}

}  // namespace

Status WriteText(const std::string& path, const std::string& text) {
  if (path == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
    return Status::Ok();
  }
  return WriteFile(path, text);
}

Status WriteBytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  return WriteFile(path,
                   std::string_view(reinterpret_cast<const char*>(bytes.data()),
                                    bytes.size()));
}

void ProgressPrinter::Report(double f, const std::string& stage) {
  if (quiet_) return;
  std::lock_guard lock(mu_);
  const int pct = static_cast<int>(std::floor(f * 100));
  if (stage == stage_ && pct < last_pct_ + 5) return;
  last_pct_ = pct;
  stage_ = stage;
  const double s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_)
          .count();
  std::fprintf(stderr, "[%3d%%] %6.1fs %s\n", pct, s, stage.c_str());
}

void AddStoreFlags(CLI::App* command,
                   storage::StoreLocation& location,
                   const std::string& data_help) {
  command->add_option("--data", location.data, data_help);
  command->add_option("--db",
                      location.db,
                      "Where the metadata lives: sqlite:DIR (the default: "
                      "DATA's) or postgresql://USER@HOST:PORT/DB");
  command->add_option("--objects",
                      location.objects,
                      "Where frames live: file:DIR (the default: DATA/frames) "
                      "or s3://BUCKET/PREFIX (credentials from "
                      "AWS_ACCESS_KEY_ID and AWS_SECRET_ACCESS_KEY)");
  command->add_option("--s3-endpoint",
                      location.s3_endpoint,
                      "The S3 server of --objects s3://, e.g. "
                      "https://s3.eu-west-1.amazonaws.com");
  command
      ->add_option("--s3-region",
                   location.s3_region,
                   "The region S3 requests are signed for")
      ->capture_default_str();
}

}  // namespace rfs::cli
