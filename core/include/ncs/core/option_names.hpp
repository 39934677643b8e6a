// Scenario options that are one of a few names ("lqr" | "place", ...) as enums: each enum
// lists its names once, the scenario reader refuses any other, and reports print them back.
#pragma once

#include <fmt/format.h>

#include <array>
#include <utility>

namespace ncs {

/// The scenario names of an option's values: specialise beside the enum with
/// `static constexpr std::array values{std::pair{"name", E::kValue}, ...};`.
template <class E>
struct OptionNames;

/// The scenario name of an option value ("?" for a value without one).
template <class E>
constexpr const char* to_string(E value) {
  for (const auto& [name, v] : OptionNames<E>::values)
    if (v == value) return name;
  return "?";
}

}  // namespace ncs

/// Options print as their scenario names.
template <class E>
requires requires { ncs::OptionNames<E>::values; }
struct fmt::formatter<E> : fmt::formatter<const char*> {
  auto format(E value, fmt::format_context& ctx) const {
    return fmt::formatter<const char*>::format(ncs::to_string(value), ctx);
  }
};
