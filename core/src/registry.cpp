#include "ncs/core/registry.hpp"

#include <fmt/format.h>

#include <numeric>

namespace ncs {

std::size_t edit_distance(std::string_view a, std::string_view b) {
  // One row of the Wagner–Fischer table: row[j] = distance(a[0..i), b[0..j)).
  std::vector<std::size_t> row(b.size() + 1);
  std::iota(row.begin(), row.end(), std::size_t{0});
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({above + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string nearest_name(std::string_view name, const std::vector<std::string>& candidates) {
  const std::size_t limit = std::max<std::size_t>(2, name.size() / 3);
  std::string best;
  std::size_t best_distance = limit + 1;
  for (const auto& c : candidates) {
    const std::size_t d = edit_distance(name, c);
    if (d < best_distance) best = c, best_distance = d;
  }
  return best;
}

std::string unknown_name_message(std::string_view name, const std::vector<std::string>& known) {
  std::string msg = fmt::format("'{}' is not one of: {}", name, fmt::join(known, ", "));
  if (known.empty()) msg += "(none registered)";
  if (const auto near = nearest_name(name, known); !near.empty())
    msg += fmt::format(" (did you mean '{}'?)", near);
  return msg;
}

}  // namespace ncs
