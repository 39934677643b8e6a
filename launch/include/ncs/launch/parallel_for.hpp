// Independent runs on several cores: seeds of a scenario, the rows of `ncs experiments`.
#pragma once

#include <cstddef>
#include <functional>

namespace ncs {

/// Calls body(i) for every i in 0..count−1 on up to `jobs` threads, the caller's among them,
/// each i exactly once and in no fixed order. The first exception a body throws is rethrown
/// once every thread has joined (the rest of the indices still run).
void parallel_for(std::size_t count, unsigned jobs, const std::function<void(std::size_t)>& body);

/// The default of --jobs: the cores std::thread reports, at least 1.
unsigned default_jobs();

}  // namespace ncs
