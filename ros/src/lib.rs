//! gear_pair_node: the gearphase model as a ROS 2 node (work in progress: the node is not
//! written yet).
