#include "app/maintenance.hpp"

#include <cstdio>
#include <memory>

#include "app/application.hpp"
#include "app/backup.hpp"
#include "app/retention.hpp"
#include "storage/run_store.hpp"

namespace nscd::app {
namespace {

int usage_error(const std::string& message) {
  std::fprintf(stderr, "granular-server: %s\n%s", message.c_str(), server_usage());
  return 2;
}

int failed(const Status& status) {
  std::fprintf(stderr, "granular-server: %s\n", status.to_string().c_str());
  return 1;
}

struct MaintenanceArgs {
  std::vector<std::string> positional;
  std::filesystem::path data_dir;
  std::optional<std::string> retain;
  bool dry_run = false;
};

// --data and GRANULAR_DATA as the server reads them, --retain, --dry-run, and the rest.
std::optional<MaintenanceArgs> read_args(
    const std::vector<std::string>& args,
    const std::function<std::optional<std::string>(const std::string&)>& getenv,
    std::string& error) {
  MaintenanceArgs read;
  read.data_dir = getenv("GRANULAR_DATA").value_or("data");
  read.retain = getenv("GRANULAR_RETAIN");
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& arg = args[i];
    const auto value = [&](const std::string& flag) -> std::optional<std::string> {
      if (arg.rfind(flag + "=", 0) == 0) return arg.substr(flag.size() + 1);
      if (arg != flag) return std::nullopt;
      if (i + 1 >= args.size()) {
        error = flag + " needs a value";
        return std::nullopt;
      }
      return args[++i];
    };
    if (auto data = value("--data")) {
      read.data_dir = *data;
    } else if (auto retain = value("--retain")) {
      read.retain = *retain;
    } else if (arg == "--dry-run") {
      read.dry_run = true;
    } else if (!error.empty()) {
      return std::nullopt;
    } else if (arg.rfind("--", 0) == 0) {
      error = arg + ": unknown argument";
      return std::nullopt;
    } else {
      read.positional.push_back(arg);
    }
  }
  return read;
}

int retain_command(const MaintenanceArgs& args) {
  if (!args.retain) return usage_error("retain needs --retain 30d|N");
  if (!args.positional.empty()) return usage_error(args.positional[0] + ": unknown argument");
  Result<RetentionPolicy> policy = parse_retention(*args.retain, "--retain");
  if (!policy.ok()) return usage_error(policy.status().to_string());
  std::error_code error;
  if (!std::filesystem::is_regular_file(args.data_dir / "runs.sqlite3", error)) {
    return failed(Status::failure("--data", args.data_dir.string() + " holds no runs.sqlite3"));
  }
  Result<std::unique_ptr<storage::RunStore>> store =
      storage::RunStore::open(args.data_dir / "runs.sqlite3");
  if (!store.ok()) return failed(store.status());
  ApiContext context;
  context.store = store.value().get();
  context.data_dir = args.data_dir;
  context.runs_dir = args.data_dir / "runs";
  Result<std::vector<ExpiredRun>> expired =
      expired_runs(context, policy.value(), storage::now_ms());
  if (!expired.ok()) return failed(expired.status());
  if (args.dry_run) {
    std::printf("would delete:\n%s", describe_expired(expired.value()).c_str());
    return 0;
  }
  std::printf("deleted:\n%s", describe_expired(delete_expired(context, expired.value())).c_str());
  return 0;
}

int backup_command(const MaintenanceArgs& args) {
  if (args.positional.size() != 1) return usage_error("backup needs one folder: backup DIR");
  Result<BackupSummary> done = backup_data_folder(args.data_dir, args.positional[0]);
  if (!done.ok()) return failed(done.status());
  std::printf("backed up %d run(s), %d run file(s), %d bed file(s), %ju bytes to %s\n",
              done.value().runs, done.value().run_files, done.value().bed_files, done.value().bytes,
              args.positional[0].c_str());
  return 0;
}

int restore_command(const MaintenanceArgs& args) {
  if (args.positional.size() != 2) return usage_error("restore needs BACKUP DIR");
  Result<BackupSummary> done = restore_data_folder(args.positional[0], args.positional[1]);
  if (!done.ok()) return failed(done.status());
  std::printf("restored %d run(s), %ju bytes to %s\n", done.value().runs, done.value().bytes,
              args.positional[1].c_str());
  return 0;
}

}  // namespace

std::optional<int> run_maintenance_command(
    const std::vector<std::string>& args,
    const std::function<std::optional<std::string>(const std::string&)>& getenv) {
  if (args.empty()) return std::nullopt;
  const std::string& command = args[0];
  if (command != "retain" && command != "backup" && command != "restore") return std::nullopt;
  std::string error;
  const std::optional<MaintenanceArgs> read = read_args(args, getenv, error);
  if (!read) return usage_error(error);
  if (command == "retain") return retain_command(*read);
  if (command == "backup") return backup_command(*read);
  return restore_command(*read);
}

}  // namespace nscd::app
