// Replays files through a fuzz target's LLVMFuzzerTestOneInput without libFuzzer, so any
// compiler (the g++ build too) runs the seed corpus and every regression input as a plain
// test: `replay_TARGET [--accepted] DIR_OR_FILE...`. A crash or a violated property aborts;
// after --accepted, every input of the next argument must be accepted as genuine (seeds are
// real encodings: a refused one is a stale corpus or a decoder refusing what its encoder
// writes). A path that does not exist is skipped (an empty regressions folder is not in git).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_check.hpp"

namespace {

std::vector<std::uint8_t> read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "replay: cannot read %s\n", path.c_str());
    std::exit(2);
  }
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t replayed = 0, refused_seeds = 0;
  for (int i = 1; i < argc; ++i) {
    const bool must_accept = std::string(argv[i]) == "--accepted";
    if (must_accept && ++i == argc) break;
    const std::filesystem::path arg(argv[i]);
    std::vector<std::filesystem::path> inputs;
    if (std::filesystem::is_directory(arg)) {
      for (const auto& entry : std::filesystem::directory_iterator(arg))
        if (entry.is_regular_file() && entry.path().filename().string().front() != '.')
          inputs.push_back(entry.path());
      std::sort(inputs.begin(), inputs.end());
    } else if (std::filesystem::exists(arg)) {
      inputs.push_back(arg);
    } else {
      std::printf("replay: %s does not exist, skipped\n", arg.c_str());
      continue;
    }
    for (const auto& input : inputs) {
      const std::vector<std::uint8_t> bytes = read_file(input);
      // An exact-size heap copy, so a read past the input is a real overflow under ASan.
      std::vector<std::uint8_t> exact(bytes.begin(), bytes.end());
      const std::size_t before = ncs::fuzz::accepted_inputs;
      LLVMFuzzerTestOneInput(exact.empty() ? nullptr : exact.data(), exact.size());
      if (must_accept && ncs::fuzz::accepted_inputs == before) {
        std::fprintf(stderr, "replay: the seed %s was refused\n", input.c_str());
        ++refused_seeds;
      }
    }
    std::printf("replay: %zu inputs from %s\n", inputs.size(), arg.c_str());
    replayed += inputs.size();
  }
  if (replayed == 0) {
    std::fprintf(stderr, "replay: no input replayed\n");
    return 1;
  }
  if (refused_seeds > 0) {
    std::fprintf(stderr,
                 "replay: %zu seeds refused; if msgs/ or a codec changed on purpose, write the "
                 "corpus again: make_fuzz_corpus tests/fuzz/corpus (docs/fuzzing.md)\n",
                 refused_seeds);
    return 1;
  }
  std::printf("replay: %zu inputs, no crash, every property held\n", replayed);
  return 0;
}
