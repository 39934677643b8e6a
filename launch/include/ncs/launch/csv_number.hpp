// Numbers for timeseries.csv: the text printf's "%.10g" and "%.9f" give, written by
// std::to_chars or, for most numbers, by scaling to 10 digits (no format string parsed per
// number: formatting was most of `ncs sim`).
#pragma once

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <iterator>
#include <string>

namespace ncs {

namespace csv_detail {

// 10^-21 .. 10^39, each the double nearest to it (the compiler rounds literals correctly).
inline constexpr double kPowersOfTen[] = {
    1e-21, 1e-20, 1e-19, 1e-18, 1e-17, 1e-16, 1e-15, 1e-14, 1e-13, 1e-12, 1e-11, 1e-10, 1e-9,
    1e-8,  1e-7,  1e-6,  1e-5,  1e-4,  1e-3,  1e-2,  1e-1,  1e0,   1e1,   1e2,   1e3,   1e4,
    1e5,   1e6,   1e7,   1e8,   1e9,   1e10,  1e11,  1e12,  1e13,  1e14,  1e15,  1e16,  1e17,
    1e18,  1e19,  1e20,  1e21,  1e22,  1e23,  1e24,  1e25,  1e26,  1e27,  1e28,  1e29,  1e30,
    1e31,  1e32,  1e33,  1e34,  1e35,  1e36,  1e37,  1e38,  1e39};
inline constexpr int kLowestPower = -21;

/// Writes ",v" as "%.10g" does when 10^-30 <= |v| < 10^31 (about) and v is not within 10^-4
/// of a tie at its 10th digit; returns nullptr (nothing written) otherwise. The scaled value
/// s = |v|·10^(9-k) in [1e9, 1e10) is off by under 3e-6 (two roundings of 2^-53 relative),
/// so away from a tie its nearest integer is the correctly rounded 10 digits. 0.6 of the
/// time of to_chars with a precision (bench_sim --benchmark_filter=Csv).
inline char* format_ten_digits(char* out, double v) {
  const double a = std::fabs(v);
  std::uint64_t bits = 0;
  std::memcpy(&bits, &a, sizeof bits);
  const int e2 = static_cast<int>(bits >> 52) - 1023;  // zero, subnormal, inf, NaN: far off
  // floor(e2·log10 2) is floor(log10 a) or one less.
  int k = static_cast<int>(std::floor(e2 * 0.30102999566398120));
  double s = 0;
  const auto scale = [&] {  // false when 10^(9-k) is not in the table
    const int i = 9 - k - kLowestPower;
    if (i < 0 || i >= static_cast<int>(std::size(kPowersOfTen))) return false;
    s = a * kPowersOfTen[i];
    return true;
  };
  if (!scale()) return nullptr;
  if (s >= 1e10) {
    ++k;
    if (!scale()) return nullptr;
  } else if (s < 1e9) {
    --k;
    if (!scale()) return nullptr;
  }
  if (!(s >= 1e9 && s < 1e10)) return nullptr;  // a power of ten rounded across: to_chars
  const double whole = std::floor(s);
  const double frac = s - whole;  // exact: s < 2^53
  if (frac > 0.5 - 1e-4 && frac < 0.5 + 1e-4) return nullptr;
  std::uint64_t r = static_cast<std::uint64_t>(whole) + (frac > 0.5 ? 1 : 0);
  if (r >= 10000000000ULL) {  // 9.999999999|5 and up carries into the next decade
    r = 1000000000ULL;
    ++k;
  }
  // Two 5-digit halves, each as one digit and two pairs: short dependency chains.
  char d[10];
  const auto five = [](char* at, std::uint32_t x) {
    static constexpr char kPairs[] =
        "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
        "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
        "8081828384858687888990919293949596979899";
    const std::uint32_t hi = x / 10000, lo = x % 10000;
    at[0] = static_cast<char>('0' + hi);
    std::memcpy(at + 1, kPairs + 2 * (lo / 100), 2);
    std::memcpy(at + 3, kPairs + 2 * (lo % 100), 2);
  };
  five(d, static_cast<std::uint32_t>(r / 100000));
  five(d + 5, static_cast<std::uint32_t>(r % 100000));
  int last = 9;  // "%g" drops trailing zeros
  while (last > 0 && d[last] == '0') --last;
  *out++ = ',';
  if (v < 0) *out++ = '-';
  if (k >= -4 && k < 10) {  // style f with 9 - k decimals
    if (k >= 0) {
      std::memcpy(out, d, static_cast<std::size_t>(k + 1));
      out += k + 1;
      if (last > k) {
        *out++ = '.';
        std::memcpy(out, d + k + 1, static_cast<std::size_t>(last - k));
        out += last - k;
      }
    } else {
      std::memcpy(out, "0.0000", static_cast<std::size_t>(1 - k));  // "0." and -k-1 zeros
      out += 1 - k;
      std::memcpy(out, d, static_cast<std::size_t>(last + 1));
      out += last + 1;
    }
    return out;
  }
  *out++ = d[0];  // style e
  if (last > 0) {
    *out++ = '.';
    std::memcpy(out, d + 1, static_cast<std::size_t>(last));
    out += last;
  }
  *out++ = 'e';
  *out++ = k < 0 ? '-' : '+';
  const int x = k < 0 ? -k : k;  // 5..30
  *out++ = static_cast<char>('0' + x / 10);
  *out++ = static_cast<char>('0' + x % 10);
  return out;
}

/// Appends ",v" as "%.10g" by std::to_chars alone: the fallback, and the fast path's yardstick
/// in bench_sim.
inline void append_with_to_chars(std::string& line, double v) {
  char buf[32];  // ",-1.234567891e-308" is 18 characters
  buf[0] = ',';
  const auto res = std::to_chars(buf + 1, buf + sizeof buf, v, std::chars_format::general, 10);
  line.append(buf, res.ptr);
}

}  // namespace csv_detail

/// Appends ",v" with 10 significant digits ("%.10g": 0.1, 1e-05, -3.141592654, nan, inf).
inline void append_csv_number(std::string& line, double v) {
  char buf[32];
  if (char* end = csv_detail::format_ten_digits(buf, v)) {
    line.append(buf, end);
    return;
  }
  csv_detail::append_with_to_chars(line, v);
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
