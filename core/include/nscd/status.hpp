// Errors in tiers: asserts for programming errors; a Status or a Result for what can fail at
// run time (a bad setting, a body that does not fit the domain). No exception crosses the
// core's public API.
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace nscd {

/// One rejected value: the dotted name of the field at fault and a sentence for a user.
struct FieldError {
  std::string field;
  std::string message;
};

/// Success, or the list of every field that was rejected (so a user fixes them all at once).
class [[nodiscard]] Status {
 public:
  Status() = default;
  static Status failure(std::string field, std::string message) {
    Status status;
    status.add(std::move(field), std::move(message));
    return status;
  }

  void add(std::string field, std::string message) {
    errors_.push_back({std::move(field), std::move(message)});
  }
  void merge(const Status& other) {
    errors_.insert(errors_.end(), other.errors_.begin(), other.errors_.end());
  }

  bool ok() const { return errors_.empty(); }
  const std::vector<FieldError>& errors() const { return errors_; }

  /// "field: message; field: message", for logs and terminals.
  std::string to_string() const {
    std::string text;
    for (const FieldError& error : errors_) {
      if (!text.empty()) text += "; ";
      text += error.field.empty() ? error.message : error.field + ": " + error.message;
    }
    return text;
  }

 private:
  std::vector<FieldError> errors_;
};

/// A value, or the Status that explains why there is none.
template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  Result(Status status) : status_(std::move(status)) { assert(!status_.ok()); }  // NOLINT

  bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }

  T& value() & {
    assert(ok());
    return *value_;
  }
  const T& value() const& {
    assert(ok());
    return *value_;
  }
  T&& value() && {
    assert(ok());
    return std::move(*value_);
  }

 private:
  std::optional<T> value_;
  Status status_;
};

}  // namespace nscd
