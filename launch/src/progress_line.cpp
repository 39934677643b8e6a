#include "progress_line.hpp"

namespace ncs {

void ProgressLine::show(const std::string& line, bool final_line) {
  if (in_place_) {
    out_ << "\r\033[K" << line;
    shown_ = !final_line;
    if (final_line) out_ << '\n';
  } else {
    out_ << line << '\n';
  }
  out_.flush();
}

void ProgressLine::clear() {
  if (!shown_) return;
  out_ << "\r\033[K";
  shown_ = false;
}

}  // namespace ncs
