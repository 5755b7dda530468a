cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
find_package(geometry_msgs REQUIRED)
find_package(rosidl_default_generators REQUIRED)

# The message wheels export the include paths of the machine they were built on
# (/opt/python/cp311-cp311/...): point their Python targets at this interpreter's.
foreach(dep geometry_msgs std_msgs builtin_interfaces)
  set(target ${dep}::${dep}__rosidl_generator_py)
  if(TARGET ${target})
    get_target_property(dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
    list(TRANSFORM dirs REPLACE "^/opt/python/cp311-cp311/include/python3\\.11$" "${Python3_INCLUDE_DIRS}")
    list(TRANSFORM dirs REPLACE "^/opt/python/cp311-cp311/.*/numpy/_core/include$" "${Python3_NumPy_INCLUDE_DIRS}")
    set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${dirs}")
  endif()
endforeach()

rosidl_generate_interfaces(${PROJECT_NAME} "msg/TFMessage.msg" DEPENDENCIES geometry_msgs)
ament_package()
