cmake_minimum_required(VERSION 3.16)
project(cdpr_workspace_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/WorkspaceDistance.msg"
  "srv/GetWorkspaceVolume.srv"
  DEPENDENCIES std_msgs geometry_msgs
)

# The PyPI ROS wheels export CMake targets whose include directories name the
# Python of the host that built them (/opt/python/...). Replace those entries
# with this interpreter's include directory so the generated Python
# extension compiles here.
get_directory_property(_imported_targets IMPORTED_TARGETS)
foreach(_target IN LISTS _imported_targets)
  get_target_property(_includes ${_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(_includes)
    set(_fixed "")
    set(_changed FALSE)
    foreach(_dir IN LISTS _includes)
      if(_dir MATCHES "^/opt/python/")
        set(_changed TRUE)
      else()
        list(APPEND _fixed "${_dir}")
      endif()
    endforeach()
    if(_changed)
      list(APPEND _fixed ${Python3_INCLUDE_DIRS})
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_fixed}")
    endif()
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
