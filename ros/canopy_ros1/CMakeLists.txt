cmake_minimum_required(VERSION 3.0.2)
project(canopy_ros1)
# Nothing to compile: the nodes are the `canopy` binary, built with cargo.
find_package(catkin REQUIRED)
catkin_package()
catkin_install_python(PROGRAMS scripts/canopy DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
