// Reads cases as JSON on stdin, [{"A", "B", "C", "D", "Ts", "delay_s", "discrete"}], and
// prints discretize_zoh_delayed's answer for each as JSON on stdout: the testbed's side of
// tests/support/delay_oracle.py, which checks it against scipy. Exit 2 on bad input.
#include <iostream>
#include <nlohmann/json.hpp>

#include "ncs/core/state_space.hpp"

namespace {

ncs::Matrix matrix(const nlohmann::json& j, const char* name) {
  if (!j.is_array() || j.empty() || !j[0].is_array())
    throw std::invalid_argument(std::string(name) + ": expected a list of rows");
  const auto rows = static_cast<Eigen::Index>(j.size());
  const auto cols = static_cast<Eigen::Index>(j[0].size());
  ncs::Matrix M(rows, cols);
  for (Eigen::Index r = 0; r < rows; ++r) {
    const auto& row = j[static_cast<std::size_t>(r)];
    if (!row.is_array() || static_cast<Eigen::Index>(row.size()) != cols)
      throw std::invalid_argument(std::string(name) + ": rows of different lengths");
    for (Eigen::Index c = 0; c < cols; ++c)
      M(r, c) = row[static_cast<std::size_t>(c)].get<double>();
  }
  return M;
}

nlohmann::json json(const ncs::Matrix& M) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index r = 0; r < M.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < M.cols(); ++c) row.push_back(M(r, c));
    out.push_back(row);
  }
  return out;
}

}  // namespace

int main() {
  try {
    const auto cases = nlohmann::json::parse(std::cin);
    nlohmann::json out = nlohmann::json::array();
    for (const auto& c : cases) {
      ncs::StateSpace ss;
      ss.A = matrix(c.at("A"), "A");
      ss.B = matrix(c.at("B"), "B");
      ss.C = matrix(c.at("C"), "C");
      ss.D = matrix(c.at("D"), "D");
      const double Ts = c.at("Ts").get<double>();
      if (c.value("discrete", false)) ss.Ts = Ts;
      const auto z = ncs::discretize_zoh_delayed(ss, Ts, c.at("delay_s").get<double>());
      const auto aug = z.augmented();
      out.push_back({{"Phi", json(z.Phi)},
                     {"Gamma0", json(z.Gamma0)},
                     {"Gamma1", json(z.Gamma1)},
                     {"whole_periods", z.whole_periods},
                     {"fraction_s", z.fraction_s},
                     {"F", json(aug.A)},
                     {"G", json(aug.B)},
                     {"C_aug", json(aug.C)},
                     {"D_aug", json(aug.D)}});
    }
    std::cout << out.dump() << '\n';
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "delayed_zoh_dump: " << e.what() << '\n';
    return 2;
  }
}
