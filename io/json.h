// vhx internal: a minimal JSON writer for the tool's and evaluation's outputs.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

namespace vhx {
namespace json {

inline std::string quote(const std::string& s) {
  std::string o = "\"";
  for (char ch : s) {
    switch (ch) {
      case '"':
        o += "\\\"";
        break;
      case '\\':
        o += "\\\\";
        break;
      case '\n':
        o += "\\n";
        break;
      case '\t':
        o += "\\t";
        break;
      case '\r':
        o += "\\r";
        break;
      default:
        if (static_cast<unsigned char>(ch) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", ch);
          o += buf;
        } else {
          o += ch;
        }
    }
  }
  return o + "\"";
}

// A number; NaN and infinities (not JSON) become null.
inline std::string number(double v, int digits = 6) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}
inline std::string number(std::uint64_t v) { return std::to_string(v); }
inline std::string number(int v) { return std::to_string(v); }

// Builds {"k": v, ...} in insertion order.
class Object {
 public:
  Object& raw(const std::string& key, const std::string& value) {
    body_ += (body_.empty() ? "" : ", ") + quote(key) + ": " + value;
    return *this;
  }
  Object& str(const std::string& key, const std::string& value) { return raw(key, quote(value)); }
  Object& num(const std::string& key, double v, int digits = 6) {
    return raw(key, number(v, digits));
  }
  Object& num(const std::string& key, std::uint64_t v) { return raw(key, number(v)); }
  Object& num(const std::string& key, int v) { return raw(key, number(v)); }
  Object& boolean(const std::string& key, bool v) { return raw(key, v ? "true" : "false"); }
  std::string str() const { return "{" + body_ + "}"; }

 private:
  std::string body_;
};

}  // namespace json
}  // namespace vhx
