#include "nscd/api/errors.hpp"

#include <string>

namespace nscd::api {

using nlohmann::json;

nlohmann::json problem_json(int status, std::string_view title, std::string_view detail,
                            const Status& errors) {
  json list = json::array();
  for (const FieldError& error : errors.errors()) {
    list.push_back({{"field", error.field}, {"message", error.message}});
  }
  return {{"type", errors.ok() ? std::string("about:blank") : std::string(kValidationProblemType)},
          {"title", std::string(title)},
          {"status", status},
          {"detail", std::string(detail)},
          {"errors", std::move(list)}};
}

std::string_view status_title(int status) {
  switch (status) {
    case 400:
      return "Bad Request";
    case 401:
      return "Unauthorized";
    case 403:
      return "Forbidden";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 406:
      return "Not Acceptable";
    case 409:
      return "Conflict";
    case 410:
      return "Gone";
    case 411:
      return "Length Required";
    case 413:
      return "Content Too Large";
    case 415:
      return "Unsupported Media Type";
    case 422:
      return "Unprocessable Content";
    case 429:
      return "Too Many Requests";
    case 500:
      return "Internal Server Error";
    case 501:
      return "Not Implemented";
    case 503:
      return "Service Unavailable";
    default:
      return "Error";
  }
}

nlohmann::json validation_problem_json(const Status& errors, int status) {
  const std::size_t count = errors.errors().size();
  const std::string detail =
      count == 1 ? "1 field was rejected: " + errors.to_string()
                 : std::to_string(count) + " fields were rejected: " + errors.to_string();
  return problem_json(status, status_title(status), detail, errors);
}

}  // namespace nscd::api
