// The one error envelope of the API: RFC 9457 problem details, served as
// `application/problem+json` (SPEC section 4).
//
//   {"type": ..., "title": ..., "status": 422, "detail": ...,
//    "errors": [{"field": "grains", "message": "must be an integer in [10, 20000]"}]}
//
// "type": a problem that carries field errors (a validation failure) has the type
// kValidationProblemType; any other problem has "about:blank", whose meaning is the HTTP
// status itself (RFC 9457 section 4.2.1), and then the title should be the status phrase
// (status_title). "errors" is always present, empty when there are no field errors, so clients
// need no special case. A field "" names the whole body.
#pragma once

#include <nlohmann/json.hpp>
#include <string_view>

#include "nscd/status.hpp"

namespace nscd::api {

inline constexpr std::string_view kProblemContentType = "application/problem+json";
inline constexpr std::string_view kValidationProblemType =
    "https://granular-texture.invalid/problems/validation";

/// The problem document; its type is kValidationProblemType when `errors` is not ok, else
/// "about:blank".
nlohmann::json problem_json(int status, std::string_view title, std::string_view detail,
                            const Status& errors = {});

/// The reason phrase of an HTTP status ("Unprocessable Content" for 422), "Error" if unknown.
std::string_view status_title(int status);

/// A validation problem: status (422 by default), its phrase as title, a detail that counts
/// the rejected fields, and the field errors.
nlohmann::json validation_problem_json(const Status& errors, int status = 422);

}  // namespace nscd::api
