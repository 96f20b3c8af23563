// --retain: the finished runs that no study holds are deleted once they are older than a number
// of days, or beyond a number of the newest ones. The server applies it at start, after every
// run that ends and every hour; `granular-server retain` lists (--dry-run) or deletes the same
// runs without a server.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "app/api_context.hpp"
#include "nscd/status.hpp"

namespace nscd::app {

struct RetentionPolicy {
  /// Runs that finished more than this many days ago go.
  std::optional<std::int64_t> max_age_days;
  /// Only the newest this many finished runs (by their end) stay.
  std::optional<std::int64_t> keep_newest;
  bool active() const { return max_age_days || keep_newest; }
};

/// "30d" (days, 1 to 36500) or "100" (runs, 1 to 10^9); `field` names the flag in errors.
Result<RetentionPolicy> parse_retention(const std::string& text, const std::string& field);

/// A run the policy lets go, with the bytes of its files.
struct ExpiredRun {
  storage::RunRecord run;
  std::uintmax_t bytes = 0;
};

/// The runs past the policy at `now_ms`, oldest first. Runs of studies are never among them:
/// a study's runs go with their study.
Result<std::vector<ExpiredRun>> expired_runs(const ApiContext& context,
                                             const RetentionPolicy& policy, std::int64_t now_ms);

/// Deletes `runs` as DELETE /runs/{id} does (the row, then the files; the caches); returns
/// those deleted (a run deleted meanwhile by someone else is skipped).
std::vector<ExpiredRun> delete_expired(const ApiContext& context,
                                       const std::vector<ExpiredRun>& runs);

/// One line per run ("id status finished_at bytes name") and a total, for --dry-run and logs.
std::string describe_expired(const std::vector<ExpiredRun>& runs);

}  // namespace nscd::app
