//! The live ROS 2 node: parameters, subscriptions, a worker, publications.
