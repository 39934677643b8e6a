// ncs-estimator: thin main over EstimatorNode.
#include "ncs/estimator/estimator_node.hpp"

int main(int argc, char** argv) {
  return ncs::transport::node_main(
      argc, argv, "estimator",
      [](const ncs::transport::NodeContext& c) { return std::make_unique<ncs::EstimatorNode>(c); });
}
