// toml++'s implementation, compiled from Debian's headers with std::from_chars for floats
// (TOML_FLOAT_CHARCONV=1, set on ncs_toml for every includer). The packaged
// libtomlplusplus.so reads each float through a std::stringstream, because toml++ turns
// from_chars off for every GCC: 3.5 µs a number, 10 of the 12 ms a 50-state scenario took
// to load.
//
// The parser states its preconditions as TOML_ASSERT_ASSUME, which under NDEBUG is
// __builtin_assume for Clang, and input can break one: a table header whose key starts
// with no key character ("[!]") reaches parse_key, whose own error path then runs under a
// false assumption. Here they are never assumed: without NDEBUG, TOML_ASSERT_ASSUME is
// TOML_ASSERT, which does nothing (the parser's error path runs, as it does with GCC, which
// has no __builtin_assume) or, with NCS_TOML_TRAP_ASSUMPTIONS, traps so a fuzzer sees it.
#undef NDEBUG
#ifdef NCS_TOML_TRAP_ASSUMPTIONS
#define TOML_ASSERT(expr) ((expr) ? static_cast<void>(0) : __builtin_trap())
#else
#define TOML_ASSERT(expr) static_cast<void>(0)
#endif
#define TOML_IMPLEMENTATION
#include <toml++/toml.h>
