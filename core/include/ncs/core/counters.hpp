// Named event counts a node reports: the same names in its heartbeats, in `ncs sim` and
// in summary.json, whichever mode ran it.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace ncs {

using CounterList = std::vector<std::pair<std::string, std::int64_t>>;

inline void add_counter(CounterList& out, std::string name, std::uint64_t value) {
  out.emplace_back(std::move(name), static_cast<std::int64_t>(value));
}

}  // namespace ncs
