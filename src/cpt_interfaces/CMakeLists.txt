cmake_minimum_required(VERSION 3.16)
project(cpt_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter Development)

# The PyPI ros-jazzy-* wheels export <pkg>::<pkg>__rosidl_generator_py targets whose
# INTERFACE_INCLUDE_DIRECTORIES name the wheel build machine's Python include dir
# (/opt/python/cp311-cp311/include/python3.11), which does not exist here and makes CMake
# generation fail. Point them at this interpreter's headers. On a real ROS install the
# targets are correct and this loop changes nothing of substance.
foreach(_dep builtin_interfaces std_msgs geometry_msgs service_msgs type_description_interfaces)
  set(_tgt "${_dep}::${_dep}__rosidl_generator_py")
  if(TARGET ${_tgt})
    set_target_properties(${_tgt} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS}")
  endif()
endforeach()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Concentration.msg"
  "msg/GuidanceCommand.msg"
  "msg/Lcdp.msg"
  "msg/SourceIdentificationZone.msg"
  "msg/SourceVerification.msg"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
