// ncs-plant: thin main over PlantNode.
#include "ncs/plant/plant_node.hpp"

int main(int argc, char** argv) {
  return ncs::transport::node_main(argc, argv, "plant", [](const ncs::transport::NodeContext& c) {
    return std::make_unique<ncs::PlantNode>(c);
  });
}
