// Numbers for timeseries.csv: the text printf's "%.10g" and "%.9f" give, written by
// std::to_chars (no format string parsed per number: formatting was most of `ncs sim`).
#pragma once

#include <charconv>
#include <cstdint>
#include <string>

namespace ncs {

/// Appends ",v" with 10 significant digits ("%.10g": 0.1, 1e-05, -3.141592654, nan, inf).
inline void append_csv_number(std::string& line, double v) {
  char buf[32];  // ",-1.234567891e-308" is 18 characters
  buf[0] = ',';
  const auto res = std::to_chars(buf + 1, buf + sizeof buf, v, std::chars_format::general, 10);
  line.append(buf, res.ptr);
}

/// Appends a time t [s] with 9 decimals ("%.9f"), nanosecond resolution. |t| < 1e30.
inline void append_csv_time(std::string& line, double t_s) {
  char buf[48];
  const auto res = std::to_chars(buf, buf + sizeof buf, t_s, std::chars_format::fixed, 9);
  line.append(buf, res.ec == std::errc{} ? res.ptr : buf);
}

inline void append_csv_count(std::string& line, std::uint64_t k) {
  char buf[24];
  const auto res = std::to_chars(buf, buf + sizeof buf, k);
  line.append(buf, res.ptr);
}

}  // namespace ncs
