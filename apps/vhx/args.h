// The vhx tool's argument parser: --name value options and --flag switches,
// with one-line errors that name the option.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "vhx/backend.h"
#include "vhx/status.h"

namespace vhx_cli {

class Args {
 public:
  Args(std::string command, std::string synopsis)
      : command_(std::move(command)), synopsis_(std::move(synopsis)) {}

  // Declares an option taking a value (repeatable options keep every value).
  void option(const std::string& name, const std::string& value, const std::string& help,
              bool repeatable = false);
  void flag(const std::string& name, const std::string& help);

  // argv[first..argc) are this command's arguments.
  vhx::Status parse(int argc, char** argv, int first);
  bool help() const { return help_; }
  std::string usage() const;

  bool has(const std::string& name) const { return values_.count(name) > 0; }
  std::string get(const std::string& name, const std::string& fallback = "") const;
  std::vector<std::string> all(const std::string& name) const;

  vhx::Status get_float(const std::string& name, float fallback, float* out) const;
  vhx::Status get_int(const std::string& name, long long fallback, long long lo, long long hi,
                      long long* out) const;
  vhx::Status get_int_list(const std::string& name, const std::vector<int>& fallback,
                           std::vector<int>* out) const;
  vhx::Status get_backend(vhx::Backend* out) const;  // --backend cpu|cuda
  // --name as a fraction: "0.05" or "5%".
  vhx::Status get_fraction(const std::string& name, double fallback, double* out) const;

  const std::string& command() const { return command_; }

 private:
  struct Spec {
    std::string value, help;
    bool takes_value = false, repeatable = false;
  };
  std::string command_, synopsis_;
  std::vector<std::pair<std::string, Spec>> specs_;
  std::map<std::string, std::vector<std::string>> values_;
  bool help_ = false;
};

// Prints "vhx <command>: error: <message>" to stderr; returns the exit code.
int fail(const std::string& command, const vhx::Status& status);
int fail(const std::string& command, const std::string& message, int code = 1);
// Exit codes: 0 success, 1 the work failed (input, data, device), 2 usage.
constexpr int kExitUsage = 2;

}  // namespace vhx_cli
