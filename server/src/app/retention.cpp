#include "app/retention.hpp"

#include <algorithm>
#include <charconv>
#include <filesystem>
#include <system_error>

#include "app/route_helpers.hpp"
#include "storage/checkpoint_file.hpp"
#include "storage/layout.hpp"
#include "storage/uploaded_beds.hpp"
#include "storage/xdmf.hpp"

namespace nscd::app {
namespace {

constexpr std::int64_t kDayMs = std::int64_t{24} * 3600 * 1000;

std::uintmax_t run_bytes(const ApiContext& context, const std::string& id) {
  const std::filesystem::path file = storage::run_file_path(context.runs_dir, id);
  std::uintmax_t bytes = storage::checkpoint_bytes(storage::checkpoint_path(file));
  for (const std::filesystem::path& path : {file, storage::xdmf_path(file)}) {
    std::error_code error;
    const std::uintmax_t size = std::filesystem::file_size(path, error);
    if (!error) bytes += size;
  }
  return bytes;
}

std::int64_t ended_ms(const storage::RunRecord& run) {
  return run.finished_ms.value_or(run.created_ms);
}

}  // namespace

Result<RetentionPolicy> parse_retention(const std::string& text, const std::string& field) {
  const bool days = !text.empty() && text.back() == 'd';
  const std::string number = days ? text.substr(0, text.size() - 1) : text;
  std::int64_t value = 0;
  const auto [end, error] = std::from_chars(number.data(), number.data() + number.size(), value);
  const std::int64_t high = days ? 36500 : 1000000000;
  if (number.empty() || error != std::errc() || end != number.data() + number.size() || value < 1 ||
      value > high) {
    return Status::failure(field,
                           "must be a number of days (\"30d\", 1 to 36500) or of runs to "
                           "keep (\"100\", 1 to 10^9), not '" +
                               text + "'");
  }
  RetentionPolicy policy;
  if (days) {
    policy.max_age_days = value;
  } else {
    policy.keep_newest = value;
  }
  return policy;
}

Result<std::vector<ExpiredRun>> expired_runs(const ApiContext& context,
                                             const RetentionPolicy& policy, std::int64_t now_ms) {
  Result<std::vector<storage::RunRecord>> finished = context.store->unheld_finished_runs();
  if (!finished.ok()) return finished.status();
  std::vector<storage::RunRecord> runs = std::move(finished).value();
  // Newest end first; ties by insertion, newest first.
  std::stable_sort(runs.begin(), runs.end(), [](const auto& a, const auto& b) {
    return ended_ms(a) != ended_ms(b) ? ended_ms(a) > ended_ms(b) : a.seq > b.seq;
  });
  std::vector<ExpiredRun> expired;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const bool too_old =
        policy.max_age_days && now_ms - ended_ms(runs[i]) > *policy.max_age_days * kDayMs;
    const bool too_many = policy.keep_newest && static_cast<std::int64_t>(i) >= *policy.keep_newest;
    if (too_old || too_many) expired.push_back({runs[i], run_bytes(context, runs[i].id)});
  }
  std::reverse(expired.begin(), expired.end());
  return expired;
}

std::vector<ExpiredRun> delete_expired(const ApiContext& context,
                                       const std::vector<ExpiredRun>& runs) {
  std::vector<ExpiredRun> deleted;
  for (const ExpiredRun& expired : runs) {
    if (context.store->remove(expired.run.id) != storage::Transition::done) continue;
    remove_run_files(context, expired.run.id);
    if (context.textures) context.textures->erase(expired.run.id);
    if (context.responses) context.responses->erase(expired.run.id);
    deleted.push_back(expired);
  }
  return deleted;
}

std::string describe_expired(const std::vector<ExpiredRun>& runs) {
  std::string text;
  std::uintmax_t total = 0;
  for (const ExpiredRun& expired : runs) {
    const storage::RunRecord& run = expired.run;
    text += run.id;
    text += ' ';
    text += storage::to_string(run.status);
    text += ' ';
    text += storage::format_rfc3339(ended_ms(run));
    text += ' ';
    text += std::to_string(expired.bytes);
    text += ' ';
    text += run.name.empty() ? "-" : run.name;
    text += '\n';
    total += expired.bytes;
  }
  text += std::to_string(runs.size());
  text += " run(s), ";
  text += std::to_string(total);
  text += " bytes\n";
  return text;
}

}  // namespace nscd::app
