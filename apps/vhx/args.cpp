#include "apps/vhx/args.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

namespace vhx_cli {

using vhx::Code;
using vhx::Status;

namespace {
Status usage_error(const std::string& m) { return Status(Code::kInvalidArgument, m); }
}  // namespace

void Args::option(const std::string& name, const std::string& value, const std::string& help,
                  bool repeatable) {
  specs_.push_back({name, Spec{value, help, true, repeatable}});
}

void Args::flag(const std::string& name, const std::string& help) {
  specs_.push_back({name, Spec{"", help, false, false}});
}

Status Args::parse(int argc, char** argv, int first) {
  for (int k = first; k < argc; ++k) {
    std::string a = argv[k];
    if (a == "-h" || a == "--help") {
      help_ = true;
      continue;
    }
    std::string inline_value;
    bool has_inline = false;
    const std::size_t eq = a.find('=');
    if (a.rfind("--", 0) == 0 && eq != std::string::npos) {
      inline_value = a.substr(eq + 1);
      a = a.substr(0, eq);
      has_inline = true;
    }
    if (a.rfind("--", 0) != 0) {
      return usage_error("unexpected argument '" + a + "' (options start with --; see vhx " +
                         command_ + " --help)");
    }
    const std::string name = a.substr(2);
    const Spec* spec = nullptr;
    for (const auto& [n, s] : specs_) {
      if (n == name) spec = &s;
    }
    if (spec == nullptr) {
      return usage_error("unknown option --" + name + " (see vhx " + command_ + " --help)");
    }
    if (!spec->takes_value) {
      if (has_inline) return usage_error("--" + name + " takes no value");
      values_[name].push_back("1");
      continue;
    }
    std::string v;
    if (has_inline) {
      v = inline_value;
    } else {
      if (k + 1 >= argc) return usage_error("--" + name + " needs a value (" + spec->value + ")");
      v = argv[++k];
    }
    if (values_.count(name) && !spec->repeatable) {
      return usage_error("--" + name + " is given twice");
    }
    values_[name].push_back(v);
  }
  return Status::Ok();
}

std::string Args::usage() const {
  std::ostringstream os;
  os << "usage: vhx " << command_ << " " << synopsis_ << "\n\noptions:\n";
  for (const auto& [n, s] : specs_) {
    std::string left = "  --" + n + (s.takes_value ? " " + s.value : "");
    if (left.size() < 28)
      left.append(28 - left.size(), ' ');
    else
      left += "  ";
    os << left << s.help << "\n";
  }
  os << "  --help                    this text\n";
  return os.str();
}

std::string Args::get(const std::string& name, const std::string& fallback) const {
  auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second.back();
}

std::vector<std::string> Args::all(const std::string& name) const {
  auto it = values_.find(name);
  return it == values_.end() ? std::vector<std::string>{} : it->second;
}

Status Args::get_float(const std::string& name, float fallback, float* out) const {
  if (!has(name)) {
    *out = fallback;
    return Status::Ok();
  }
  const std::string v = get(name);
  char* end = nullptr;
  const float f = std::strtof(v.c_str(), &end);
  if (v.empty() || end != v.c_str() + v.size()) {
    return usage_error("--" + name + ": '" + v + "' is not a number");
  }
  *out = f;
  return Status::Ok();
}

Status Args::get_int(const std::string& name, long long fallback, long long lo, long long hi,
                     long long* out) const {
  if (!has(name)) {
    *out = fallback;
    return Status::Ok();
  }
  const std::string v = get(name);
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(v.c_str(), &end, 10);
  if (v.empty() || end != v.c_str() + v.size() || errno != 0) {
    return usage_error("--" + name + ": '" + v + "' is not an integer");
  }
  if (x < lo || x > hi) {
    return usage_error("--" + name + ": " + v + " is out of range [" + std::to_string(lo) + ", " +
                       std::to_string(hi) + "]");
  }
  *out = x;
  return Status::Ok();
}

Status Args::get_int_list(const std::string& name, const std::vector<int>& fallback,
                          std::vector<int>* out) const {
  if (!has(name)) {
    *out = fallback;
    return Status::Ok();
  }
  std::vector<int> list;
  std::stringstream ss(get(name));
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const long v = std::strtol(item.c_str(), &end, 10);
    if (item.empty() || end != item.c_str() + item.size()) {
      return usage_error("--" + name + ": '" + get(name) +
                         "' is not a comma-separated list of integers");
    }
    if (v < 1 || v > 1 << 20) {
      return usage_error("--" + name + ": " + item + " must be between 1 and 1048576");
    }
    list.push_back(static_cast<int>(v));
  }
  *out = list;
  return Status::Ok();
}

Status Args::get_backend(vhx::Backend* out) const {
  const std::string b = get("backend", "cpu");
  if (b == "cpu") {
    *out = vhx::Backend::kCpu;
  } else if (b == "cuda") {
    *out = vhx::Backend::kCuda;
  } else {
    return usage_error("--backend: '" + b + "' is not a backend (use cpu or cuda)");
  }
  return Status::Ok();
}

Status Args::get_fraction(const std::string& name, double fallback, double* out) const {
  if (!has(name)) {
    *out = fallback;
    return Status::Ok();
  }
  std::string v = get(name);
  const bool percent = !v.empty() && v.back() == '%';
  if (percent) v.pop_back();
  char* end = nullptr;
  double x = std::strtod(v.c_str(), &end);
  if (v.empty() || end != v.c_str() + v.size() || !std::isfinite(x)) {
    return usage_error("--" + name + ": '" + get(name) + "' is not a fraction (e.g. 0.05 or 5%)");
  }
  if (percent) x /= 100.0;
  if (x < 0.0 || x > 1.0) {
    return usage_error("--" + name + ": " + get(name) + " is not between 0 and 1 (or 0% and 100%)");
  }
  *out = x;
  return Status::Ok();
}

int fail(const std::string& command, const Status& status) {
  std::fprintf(stderr, "vhx %s: error: %s\n", command.c_str(), status.message().c_str());
  return 1;
}

int fail(const std::string& command, const std::string& message, int code) {
  std::fprintf(stderr, "vhx %s: error: %s\n", command.c_str(), message.c_str());
  return code;
}

}  // namespace vhx_cli
