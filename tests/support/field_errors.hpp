// What a test asks of a rejected Status: which fields it names, and the message for one.
#pragma once

#include <set>
#include <string>
#include <vector>

#include "nscd/status.hpp"

namespace nscd::test_support {

/// The fields named, in the order they were reported (a field twice appears twice).
inline std::vector<std::string> fields_in_order(const Status& status) {
  std::vector<std::string> fields;
  for (const FieldError& error : status.errors()) fields.push_back(error.field);
  return fields;
}

inline std::set<std::string> fields_of(const Status& status) {
  std::set<std::string> fields;
  for (const FieldError& error : status.errors()) fields.insert(error.field);
  return fields;
}

inline bool names_field(const Status& status, const std::string& field) {
  return fields_of(status).contains(field);
}

/// The message of the first error for `field`, or a text saying there is none (so that a
/// failed comparison shows what happened).
inline std::string message_for(const Status& status, const std::string& field) {
  for (const FieldError& error : status.errors()) {
    if (error.field == field) return error.message;
  }
  return "<no error for " + field + ">";
}

}  // namespace nscd::test_support
