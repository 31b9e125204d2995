#include "io/json.hpp"

#include <cmath>
#include <cstdio>

namespace cellspread::io {

Json& Json::operator[](const std::string& key) {
  if (std::holds_alternative<std::monostate>(value_)) value_ = Object{};
  Object& members = std::get<Object>(value_);
  for (auto& [name, member] : members) {
    if (name == key) return member;
  }
  members.emplace_back(key, Json());
  return members.back().second;
}

void Json::push_back(Json value) {
  if (std::holds_alternative<std::monostate>(value_)) value_ = Array{};
  std::get<Array>(value_).push_back(std::move(value));
}

std::string Json::dump(int indent) const {
  std::string out;
  dump_to(out, indent, 0);
  out += '\n';
  return out;
}

namespace {

void append_string(std::string& out, const std::string& text) {
  out += '"';
  for (const char c : text) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char escaped[8];
          std::snprintf(escaped, sizeof escaped, "\\u%04x", c);
          out += escaped;
        } else {
          out += c;
        }
    }
  }
  out += '"';
}

}  // namespace

void Json::dump_to(std::string& out, int indent, int depth) const {
  const std::string pad(static_cast<std::size_t>(indent * (depth + 1)), ' ');
  const std::string closing_pad(static_cast<std::size_t>(indent * depth), ' ');
  if (std::holds_alternative<std::monostate>(value_)) {
    out += "null";
  } else if (const bool* flag = std::get_if<bool>(&value_)) {
    out += *flag ? "true" : "false";
  } else if (const double* number = std::get_if<double>(&value_)) {
    if (!std::isfinite(*number)) {
      out += "null";
    } else if (*number == std::floor(*number) && std::fabs(*number) < 1e15) {
      out += std::to_string(static_cast<long long>(*number));
    } else {
      char text[32];
      std::snprintf(text, sizeof text, "%.10g", *number);
      out += text;
    }
  } else if (const std::string* text = std::get_if<std::string>(&value_)) {
    append_string(out, *text);
  } else if (const Array* items = std::get_if<Array>(&value_)) {
    if (items->empty()) {
      out += "[]";
      return;
    }
    out += "[\n";
    for (std::size_t i = 0; i < items->size(); ++i) {
      out += pad;
      (*items)[i].dump_to(out, indent, depth + 1);
      out += i + 1 < items->size() ? ",\n" : "\n";
    }
    out += closing_pad + "]";
  } else if (const Object* members = std::get_if<Object>(&value_)) {
    if (members->empty()) {
      out += "{}";
      return;
    }
    out += "{\n";
    for (std::size_t i = 0; i < members->size(); ++i) {
      out += pad;
      append_string(out, (*members)[i].first);
      out += ": ";
      (*members)[i].second.dump_to(out, indent, depth + 1);
      out += i + 1 < members->size() ? ",\n" : "\n";
    }
    out += closing_pad + "}";
  }
}

}  // namespace cellspread::io
