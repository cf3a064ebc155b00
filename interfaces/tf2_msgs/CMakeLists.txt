# tf2_msgs/msg/TFMessage only: there is no tf2_msgs wheel, so `make setup` generates and builds the
# message package (C, C++, Fast DDS and Python type support) from the rosidl wheels into the venv
# (scripts/build_tf2_msgs.sh). Same name, fields and type hash (RIHS01) as ROS 2 Jazzy's tf2_msgs, so it
# talks to RViz, Foxglove and tf2 of a full ROS install over DDS and in bags.
cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)
# The wheels' exported Python targets list the include directory of the machine that built them
# (/opt/python/...), which does not exist here: drop it (the venv's Python headers are found anyway).
foreach(_pkg geometry_msgs std_msgs builtin_interfaces)
  set(_t ${_pkg}::${_pkg}__rosidl_generator_py)
  if(TARGET ${_t})
    get_target_property(_inc ${_t} INTERFACE_INCLUDE_DIRECTORIES)
    list(FILTER _inc EXCLUDE REGEX "^/opt/python")
    set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_inc}")
  endif()
endforeach()
rosidl_generate_interfaces(${PROJECT_NAME} "msg/TFMessage.msg" DEPENDENCIES geometry_msgs)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
