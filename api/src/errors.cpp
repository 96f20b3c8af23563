#include "nscd/api/errors.hpp"

#include <string>

namespace nscd::api {

using nlohmann::json;

namespace {

// The texts of a problem often quote the request (a path, a query parameter, a header), which
// may be any bytes; dump() throws on invalid UTF-8 (type_error 316), and a throw from httplib's
// error handler terminated the server (GET /%FF). Invalid sequences become U+FFFD here, with
// the JSON library's own decoder, so that every problem document can be dumped.
std::string valid_utf8(std::string_view text) {
  const std::string quoted =
      json(std::string(text)).dump(-1, ' ', false, json::error_handler_t::replace);
  return json::parse(quoted).get<std::string>();
}

}  // namespace

nlohmann::json problem_json(int status, std::string_view title, std::string_view detail,
                            const Status& errors) {
  json list = json::array();
  for (const FieldError& error : errors.errors()) {
    list.push_back({{"field", valid_utf8(error.field)}, {"message", valid_utf8(error.message)}});
  }
  return {{"type", errors.ok() ? std::string("about:blank") : std::string(kValidationProblemType)},
          {"title", valid_utf8(title)},
          {"status", status},
          {"detail", valid_utf8(detail)},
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
    case 414:
      return "URI Too Long";
    case 415:
      return "Unsupported Media Type";
    case 416:
      return "Range Not Satisfiable";
    case 417:
      return "Expectation Failed";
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
    case 507:
      return "Insufficient Storage";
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
