// toml++'s implementation, compiled from Debian's headers with std::from_chars for floats
// (TOML_FLOAT_CHARCONV=1, set on ncs_toml for every includer). The packaged
// libtomlplusplus.so reads each float through a std::stringstream, because toml++ turns
// from_chars off for every GCC: 3.5 µs a number, 10 of the 12 ms a 50-state scenario took
// to load.
#define TOML_IMPLEMENTATION
#include <toml++/toml.h>
