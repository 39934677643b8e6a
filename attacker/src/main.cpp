// ncs-attacker: thin main over AttackerNode.
#include "ncs/attacker/attacker_node.hpp"

int main(int argc, char** argv) {
  return ncs::transport::node_main(
      argc, argv, "attacker",
      [](const ncs::transport::NodeContext& c) { return std::make_unique<ncs::AttackerNode>(c); });
}
