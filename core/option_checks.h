#pragma once
// Range checks for the Check() of option structs: each throws one ValueError whose line names
// the option as the user knows it (the command-line flag when one sets it, else the
// configuration key or Struct.field), its value and the allowed range:
//
//   RequireAtLeast("--rsc-window", window, 1);   // "--rsc-window must be >= 1 (got 0)"
//   RequirePositive("sigma_end_px2", sigma);     // "sigma_end_px2 must be finite and > 0 (got -1)"
//   RequireInRange("RscOptions.eta", eta, -1.0, 1.0);
//
// NaN fails every check (every comparison with NaN is false). A command-level Check() that
// runs a nested struct's Check() turns its ValueError into the command's UsageError with
// RethrowAsUsage.
#include <cmath>
#include <string_view>
#include <type_traits>

#include <fmt/format.h>

#include "core/errors.h"

namespace paw4d {

namespace option_checks_detail {
template <class T>
bool IsFinite(T value) {
  if constexpr (std::is_floating_point_v<T>) return std::isfinite(value);
  return true;
}
}  // namespace option_checks_detail

// value >= min (and finite).
template <class T>
void RequireAtLeast(std::string_view name, T value, std::type_identity_t<T> min, std::string_view hint = {}) {
  if (!(value >= min) || !option_checks_detail::IsFinite(value))
    throw ValueError("", fmt::format("{} must be >= {} (got {})", name, min, value), std::string(hint));
}

// value > 0 and finite.
template <class T>
void RequirePositive(std::string_view name, T value, std::string_view hint = {}) {
  if (!(value > 0) || !option_checks_detail::IsFinite(value))
    throw ValueError("", fmt::format("{} must be finite and > 0 (got {})", name, value), std::string(hint));
}

// lo <= value <= hi.
template <class T>
void RequireInRange(std::string_view name, T value, std::type_identity_t<T> lo, std::type_identity_t<T> hi,
                    std::string_view hint = {}) {
  if (!(value >= lo && value <= hi))
    throw ValueError("", fmt::format("{} must be in [{}, {}] (got {})", name, lo, hi, value), std::string(hint));
}

// A condition that is not a range ("--pattern is required with allow_missing"): `problem` is the
// whole line.
inline void Require(bool condition, std::string_view problem, std::string_view hint = {}) {
  if (!condition) throw ValueError("", std::string(problem), std::string(hint));
}

// Runs `check` (a nested struct's Check()) and rethrows its ValueError as a UsageError with the
// same line, so that a command reports every bad option alike (exit code 2).
template <class F>
void RethrowAsUsage(F&& check) {
  try {
    check();
  } catch (const ValueError& e) {
    throw UsageError(e.file(), e.problem(), e.hint());
  }
}

}  // namespace paw4d
