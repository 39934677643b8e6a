// CsvRowWriter: the rows a writer thread formats are, byte for byte, what printf's "%.9f"
// and "%.10g" give, in order, across batch boundaries and with the queue full.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <ios>
#include <istream>
#include <limits>
#include <random>
#include <sstream>
#include <string>

#include "ncs/launch/csv_row_writer.hpp"

namespace ncs {
namespace {

std::string printf_fixed9(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9f", v);
  return buf;
}

std::string printf_g10(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// With one formatting thread (the default) and with several, which format batches side by
// side and must still write them in order.
class CsvRowWriterThreads : public ::testing::TestWithParam<std::size_t> {};

TEST_P(CsvRowWriterThreads, WritesWhatPrintfWritesInOrderAcrossManyBatches) {
  std::ostringstream out;
  std::string expected;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double specials[] = {0.0,
                             -0.0,
                             1e-300,
                             -1e300,
                             0.1,
                             123456789.123,
                             std::numeric_limits<double>::quiet_NaN(),
                             std::numeric_limits<double>::infinity()};
  // Enough rows for dozens of batches: the loop outruns the writer and waits for room.
  const std::uint64_t rows = 40 * CsvRowWriter::kRowsPerBatch + 17;
  {
    CsvRowWriter w(out, GetParam());
    for (std::uint64_t k = 0; k < rows; ++k) {
      const double t = static_cast<double>(k) * 0.01;
      w.time(t);
      expected += printf_fixed9(t);
      w.count(k);
      expected += "," + std::to_string(k);
      for (int c = 0; c < 6; ++c) {
        const double v = c < 2 ? specials[(k + static_cast<std::uint64_t>(c)) % 8]
                               : normal(rng) * std::pow(10.0, c * 3 - 9);
        w.number(v);
        std::string text = printf_g10(v);
        if (std::isnan(v)) text = "nan";  // glibc may print "-nan" for a negative NaN
        expected += "," + text;
      }
      w.empty();
      expected += ",";
      w.flag(k % 3 == 0);
      expected += k % 3 == 0 ? ",1" : ",0";
      w.end_row();
      expected += "\n";
    }
    w.close();
    w.close();  // idempotent
  }
  EXPECT_EQ(out.str().size(), expected.size());
  EXPECT_TRUE(out.str() == expected);
}

// A stream that fails part way (a full disk): close() throws what the writing thread hit,
// nothing hangs (neither the loop waiting for room nor a thread waiting for its turn), and
// what reached the stream before the failure is the first rows, in order.
TEST_P(CsvRowWriterThreads, AStreamThatFailsIsReportedAtCloseAndNothingHangs) {
  struct FailingBuffer : std::stringbuf {
    std::size_t room = 3 * CsvRowWriter::kRowsPerBatch * 16;  // a few batches' worth
    std::streamsize xsputn(const char* s, std::streamsize n) override {
      if (static_cast<std::size_t>(n) > room) return 0;
      room -= static_cast<std::size_t>(n);
      return std::stringbuf::xsputn(s, n);
    }
  } buffer;
  std::ostream out(&buffer);
  out.exceptions(std::ios::badbit);
  CsvRowWriter w(out, GetParam());
  for (std::uint64_t k = 0; k < 20 * CsvRowWriter::kRowsPerBatch; ++k) {
    w.count(k);
    w.end_row();
  }
  EXPECT_THROW(w.close(), std::ios::failure);
  std::istringstream written(buffer.str());
  std::string line;
  std::uint64_t k = 0;
  while (std::getline(written, line)) EXPECT_EQ(line, "," + std::to_string(k++));
  EXPECT_GE(k, CsvRowWriter::kRowsPerBatch) << "batches before the failure were written";
  EXPECT_NO_THROW(w.close()) << "a second close() has nothing left to report";
}

INSTANTIATE_TEST_SUITE_P(FormattingThreads, CsvRowWriterThreads, ::testing::Values(1, 2, 4));

TEST(CsvRowWriter, ADestroyedWriterHasWrittenEveryRow) {
  std::ostringstream out;
  {
    CsvRowWriter w(out);
    for (int k = 0; k < 3; ++k) {
      w.time(k);
      w.number(0.5);
      w.end_row();
    }
  }  // no close(): the destructor drains and joins
  EXPECT_EQ(out.str(), "0.000000000,0.5\n1.000000000,0.5\n2.000000000,0.5\n");
}

}  // namespace
}  // namespace ncs
