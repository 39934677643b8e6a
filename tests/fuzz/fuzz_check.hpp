// What every fuzz target shares: the libFuzzer entry point's signature and a check that
// aborts (a crash to libFuzzer, a failed test to the replay) naming the broken property.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace ncs::fuzz {
/// Inputs the target accepted as genuine (a sample decoded, a scenario loaded): the replay's
/// `--accepted DIR` requires it of every seed, so a decoder refusing real encodings shows.
inline std::size_t accepted_inputs = 0;
}  // namespace ncs::fuzz

/// Aborts with the file, line and property when `condition` is false.
#define NCS_FUZZ_CHECK(condition)                                                                  \
  do {                                                                                             \
    if (!(condition)) {                                                                            \
      std::fprintf(stderr, "%s:%d: fuzz property violated: %s\n", __FILE__, __LINE__, #condition); \
      std::abort();                                                                                \
    }                                                                                              \
  } while (false)
