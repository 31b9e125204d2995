#pragma once
// A small JSON document builder for machine-readable reports (`cellspread params --json`).
// Objects keep insertion order so the report reads in the order it was built.

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace cellspread::io {

class Json {
 public:
  using Array = std::vector<Json>;
  using Object = std::vector<std::pair<std::string, Json>>;

  Json() = default;                                   // null
  Json(std::nullptr_t) {}                             // null
  Json(bool value) : value_(value) {}
  Json(double value) : value_(value) {}
  Json(int value) : value_(static_cast<double>(value)) {}
  Json(long value) : value_(static_cast<double>(value)) {}
  Json(long long value) : value_(static_cast<double>(value)) {}
  Json(std::string value) : value_(std::move(value)) {}
  Json(const char* value) : value_(std::string(value)) {}
  Json(std::optional<double> value) {
    if (value) value_ = *value;
  }
  static Json array() { Json j; j.value_ = Array{}; return j; }
  static Json object() { Json j; j.value_ = Object{}; return j; }

  /// Object member access; creates the member (and turns null into an object) if needed.
  /// The reference is valid until the next member is added to this object.
  Json& operator[](const std::string& key);
  /// Appends to an array (turns null into an array).
  void push_back(Json value);

  /// Serialises with two-space indentation. Non-finite numbers become null.
  std::string dump(int indent = 2) const;

 private:
  void dump_to(std::string& out, int indent, int depth) const;
  std::variant<std::monostate, bool, double, std::string, Array, Object> value_;
};

}  // namespace cellspread::io
