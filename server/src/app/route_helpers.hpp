// What the routes of runs, beds, clusters and studies share: the problem responses, query and
// body checks, page tokens, Idempotency-Key replays, the run a path names, and the binding of
// handlers to their context (the token itself is checked in auth.hpp).
#pragma once

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "app/api_context.hpp"
#include "http/http_server.hpp"
#include "nscd/status.hpp"

namespace nscd::app {

inline constexpr int kDefaultLimit = 20;
inline constexpr int kMaxLimit = 100;

http::Response problem(int status, const std::string& detail);
/// A problem+json naming every rejected field.
http::Response validation_problem(const Status& errors, int status = 422);
http::Response json_ok(const nlohmann::json& body, int status = 200);
/// Removes a run's file and its checkpoint: the run was deleted, or cancelled (it will not
/// resume; a worker running it removes them too once the cancellation is recorded).
void remove_run_files(const ApiContext& context, const std::string& id);
/// Unknown query parameters are errors, like unknown body fields (SPEC section 4).
Status check_query(const http::Request& request, std::initializer_list<std::string_view> allowed);
std::optional<std::int64_t> parse_integer(const std::string& text);
/// The items of a comma-separated query value ("a,b,,c" has an empty third item).
std::vector<std::string> split_list(const std::string& text);
std::optional<double> parse_number(const std::string& text);
std::string encode_page_token(std::int64_t before);
/// A list's `limit` (default kDefaultLimit) and `page_token` (where the page starts).
struct PageQuery {
  int limit = kDefaultLimit;
  std::optional<std::int64_t> before;
};
/// Reads them from the query, adding what is wrong with them to `errors`.
PageQuery read_page_query(const http::Request& request, Status& errors);
std::optional<std::int64_t> decode_page_token(const std::string& token);
/// A route's handler, given the context it serves.
using ApiHandler = http::Response (*)(const ApiContext&, const http::Request&);
/// The handler bound to `context` (which must outlive it).
http::Handler bind_handler(const ApiContext& context, ApiHandler handler);
/// A read: behind the token when the server was started with --reads token.
http::Handler bind_read_handler(const ApiContext& context, ApiHandler handler);
/// The texture document of a succeeded run, from the cache or its file.
Result<std::shared_ptr<const std::string>> load_texture(const ApiContext& context,
                                                        const storage::RunRecord& run);
/// The Idempotency-Key of a creating POST, or the 400 of a malformed one.
struct KeyRead {
  std::optional<storage::IdempotencyKey> key;  ///< nullopt: the request has none
  std::optional<http::Response> failure;
};
/// Reads the header (1 to 255 visible ASCII characters, bare or as a quoted string) for the
/// route `scope`; the fingerprint is the hash of `canonical_body`, the body as the server
/// understood it (so that a retry that differs in spacing or field order is the same body).
KeyRead read_idempotency_key(const http::Request& request, const std::string& scope,
                             const std::string& canonical_body);
/// The header of an answer that replays the first one.
inline constexpr const char* kReplayedHeader = "Idempotent-Replayed";
/// The answer to a retry of a creating POST: 202 with the resource `id` the first made
/// (as `render` shows it now), its Location under `prefix`, and Idempotent-Replayed: true; a
/// 404 if it has been deleted since.
http::Response replay(
    const std::string& id, const std::string& prefix,
    const std::function<std::optional<nlohmann::json>(const std::string&)>& render);
/// The run of a request's path (its first path parameter), or the response that explains why
/// there is none (404, or 503 when the store cannot be read).
struct Lookup {
  std::optional<storage::RunRecord> run;
  std::optional<http::Response> failure;
};
Lookup find_run(const ApiContext& context, const http::Request& request);
/// The same for a run that has succeeded (its file is there); 409 while it has not.
Lookup find_finished_run(const ApiContext& context, const http::Request& request);
/// A body labelled as something else than JSON: the 415 to answer.
/// The 507 of --max-disk when `new_runs` more runs, and `new_bytes` written at once, would take
/// the data folder past it: its use now, plus the runs queued and running and the new ones at
/// the mean size of the run files it holds. The problem document carries `used_bytes`,
/// `projected_bytes` and `limit_bytes`. nullopt: within the limit (or none).
std::optional<http::Response> refuse_over_quota(const ApiContext& context, std::int64_t new_runs,
                                                std::uintmax_t new_bytes = 0);

std::optional<http::Response> check_json_type(const http::Request& request);

}  // namespace nscd::app
