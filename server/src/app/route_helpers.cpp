#include "app/route_helpers.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <system_error>

#include "app/auth.hpp"
#include "nscd/api/errors.hpp"
#include "nscd/api/hash.hpp"
#include "storage/checkpoint_file.hpp"
#include "storage/layout.hpp"
#include "storage/run_file.hpp"
#include "storage/uploaded_beds.hpp"
#include "storage/xdmf.hpp"

namespace nscd::app {
namespace {

using http::Request;
using http::Response;
using nlohmann::json;

}  // namespace

Response problem(int status, const std::string& detail) {
  return http::problem_response(status, detail);
}

Response validation_problem(const Status& errors, int status) {
  Response response;
  response.status = status;
  response.content_type = std::string(api::kProblemContentType);
  response.body = api::validation_problem_json(errors, status).dump();
  return response;
}

Response json_ok(const json& body, int status) {
  return http::json_response(status, body.dump());
}

void remove_run_files(const ApiContext& context, const std::string& id) {
  const std::filesystem::path file = storage::run_file_path(context.runs_dir, id);
  std::uintmax_t reclaimed = storage::remove_checkpoint(storage::checkpoint_path(file));
  for (const std::filesystem::path& path : {file, storage::xdmf_path(file)}) {
    std::error_code error;
    const std::uintmax_t bytes = std::filesystem::file_size(path, error);
    if (std::filesystem::remove(path, error) && !error) reclaimed += bytes;
  }
  if (context.metrics) context.metrics->observe_reclaimed(reclaimed);
}

// Unknown query parameters are errors, like unknown body fields (SPEC section 4).
Status check_query(const Request& request, std::initializer_list<std::string_view> allowed) {
  Status status;
  for (const auto& [name, value] : request.query) {
    if (std::find(allowed.begin(), allowed.end(), name) == allowed.end()) {
      status.add(name, "unknown query parameter");
    }
  }
  return status;
}

std::optional<std::int64_t> parse_integer(const std::string& text) {
  std::int64_t value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return value;
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> items;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find(',', start);
    if (end == std::string::npos) end = text.size();
    items.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  return items;
}

std::optional<double> parse_number(const std::string& text) {
  if (text.empty()) return std::nullopt;
  std::size_t used = 0;
  try {
    const double value = std::stod(text, &used);
    if (used != text.size() || !std::isfinite(value)) return std::nullopt;
    return value;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

std::string encode_page_token(std::int64_t before) {
  char text[24];
  std::snprintf(text, sizeof text, "%llx", static_cast<unsigned long long>(before));
  return text;
}

PageQuery read_page_query(const Request& request, Status& errors) {
  PageQuery query;
  if (const auto text = request.query_param("limit")) {
    const auto value = parse_integer(*text);
    if (!value || *value < 1 || *value > kMaxLimit) {
      errors.add("limit", "must be an integer in [1, " + std::to_string(kMaxLimit) + "]");
    } else {
      query.limit = static_cast<int>(*value);
    }
  }
  if (const auto text = request.query_param("page_token")) {
    query.before = decode_page_token(*text);
    if (!query.before) errors.add("page_token", "is not a page token of this server");
  }
  return query;
}

std::optional<std::int64_t> decode_page_token(const std::string& token) {
  if (token.empty() || token.size() > 15) return std::nullopt;
  std::int64_t value = 0;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value, 16);
  if (error != std::errc() || end != token.data() + token.size() || value <= 0) {
    return std::nullopt;
  }
  return value;
}

// A body labelled as something else than JSON: 415.
std::optional<Response> check_json_type(const Request& request) {
  if (const auto type = request.header("content-type")) {
    const std::string media = http::lower(type->substr(0, type->find(';')));
    const std::string trimmed = media.substr(0, media.find_last_not_of(" \t") + 1);
    // `curl -d '{...}'` labels its body as a form: take it, the body must still be JSON.
    if (trimmed != "application/json" && trimmed != "application/x-www-form-urlencoded" &&
        !(trimmed.size() > 5 && trimmed.compare(trimmed.size() - 5, 5, "+json") == 0)) {
      return problem(415, "the body must be application/json, not " + *type);
    }
  }
  return std::nullopt;
}

KeyRead read_idempotency_key(const Request& request, const std::string& scope,
                             const std::string& canonical_body) {
  KeyRead read;
  const std::optional<std::string> header = request.header("idempotency-key");
  if (!header) return read;
  std::string key = *header;
  if (key.size() >= 2 && key.front() == '"' && key.back() == '"')
    key = key.substr(1, key.size() - 2);
  const bool visible =
      std::all_of(key.begin(), key.end(), [](char c) { return c > ' ' && c < 127; });
  if (key.empty() || key.size() > 255 || !visible) {
    read.failure = validation_problem(
        Status::failure("Idempotency-Key", "must be 1 to 255 visible ASCII characters"), 400);
    return read;
  }
  read.key = storage::IdempotencyKey{scope, key, api::fnv1a_hex(canonical_body)};
  return read;
}

Response replay(const std::string& id, const std::string& prefix,
                const std::function<std::optional<json>(const std::string&)>& render) {
  const std::optional<json> resource = render(id);
  if (!resource) {
    return problem(404, "the key's first request made " + prefix + id + ", deleted since");
  }
  Response response = json_ok(*resource, 202);
  response.headers.emplace_back("Location", prefix + id);
  response.headers.emplace_back(kReplayedHeader, "true");
  return response;
}

http::Handler bind_handler(const ApiContext& context, ApiHandler handler) {
  return [&context, handler](const Request& request) { return handler(context, request); };
}

http::Handler bind_read_handler(const ApiContext& context, ApiHandler handler) {
  return [&context, handler](const Request& request) {
    if (context.private_reads) {
      if (auto denied = check_token(context, request)) return *std::move(denied);
    }
    return handler(context, request);
  };
}

Result<std::shared_ptr<const std::string>> load_texture(const ApiContext& context,
                                                        const storage::RunRecord& run) {
  if (std::shared_ptr<const std::string> cached =
          context.textures->find(run.id, run.texture_etag)) {
    return cached;
  }
  Result<std::string> stored =
      storage::read_texture_json(storage::run_file_path(context.runs_dir, run.id));
  if (!stored.ok()) return stored.status();
  auto document = std::make_shared<const std::string>(std::move(stored).value());
  context.textures->put(run.id, run.texture_etag, document);
  return std::shared_ptr<const std::string>(document);
}

std::optional<Response> refuse_over_quota(const ApiContext& context, std::int64_t new_runs,
                                          std::uintmax_t new_bytes) {
  if (context.max_disk_bytes == 0) return std::nullopt;
  const DiskUse use = measure_disk_use(context.data_dir);
  std::int64_t pending = new_runs;
  if (Result<storage::StatusCounts> counts = context.store->counts(); counts.ok()) {
    pending += counts.value().queued + counts.value().running;
  }
  const std::uintmax_t mean_run =
      use.run_file_count > 0 ? use.run_files / static_cast<std::uintmax_t>(use.run_file_count) : 0;
  const std::uintmax_t used = use.total();
  const std::uintmax_t projected =
      used + new_bytes + static_cast<std::uintmax_t>(std::max<std::int64_t>(pending, 0)) * mean_run;
  if (projected <= context.max_disk_bytes) return std::nullopt;
  json document = api::problem_json(
      507, api::status_title(507),
      "the data folder holds " + std::to_string(used) +
          " bytes; with the runs queued, running "
          "and asked for (at " +
          std::to_string(mean_run) +
          " bytes each, the mean run file) it "
          "would hold " +
          std::to_string(projected) + ", past the server's --max-disk of " +
          std::to_string(context.max_disk_bytes) + " bytes. Delete runs or studies to make room");
  document["used_bytes"] = used;
  document["projected_bytes"] = projected;
  document["limit_bytes"] = context.max_disk_bytes;
  Response response;
  response.status = 507;
  response.content_type = std::string(api::kProblemContentType);
  response.body = document.dump();
  return response;
}

Lookup find_run(const ApiContext& context, const http::Request& request) {
  const std::string& id = request.path_params.at(0);
  Result<std::optional<storage::RunRecord>> found = context.store->get(id);
  if (!found.ok()) return {std::nullopt, problem(503, found.status().to_string())};
  if (!found.value()) return {std::nullopt, problem(404, "no run '" + id + "'")};
  return {std::move(*found.value()), std::nullopt};
}

Lookup find_finished_run(const ApiContext& context, const http::Request& request) {
  Lookup lookup = find_run(context, request);
  if (lookup.failure) return lookup;
  if (lookup.run->status != storage::RunStatus::succeeded) {
    const std::string status(storage::to_string(lookup.run->status));
    return {std::nullopt, problem(409, "run '" + lookup.run->id + "' is " + status +
                                           "; its results are served once it has succeeded")};
  }
  return lookup;
}

}  // namespace nscd::app
