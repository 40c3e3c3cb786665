//! Gated ROS skills (filled in below).
