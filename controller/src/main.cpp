// ncs-controller: thin main over ControllerNode.
#include "ncs/controller/controller_node.hpp"

int main(int argc, char** argv) {
  return ncs::transport::node_main(argc, argv, "controller",
                                   [](const ncs::transport::NodeContext& c) {
                                     return std::make_unique<ncs::ControllerNode>(c);
                                   });
}
