# CMAKE_PROJECT_INCLUDE for building ament_cmake packages against the ros-jazzy-* PyPI wheels.
#
# The wheels' exported CMake targets list include folders of the machine they
# were built on (for example /opt/python/cp311-cp311/include/python3.11), and
# CMake refuses imported targets whose include folders do not exist.  At the
# end of the project's top directory, drop those folders from every imported
# target.  Not needed (and harmless) on a real ROS 2 install.
function(_contact_state_drop_missing_include_dirs directory)
  get_property(_targets DIRECTORY "${directory}" PROPERTY IMPORTED_TARGETS)
  foreach(_target IN LISTS _targets)
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(_dirs)
      set(_kept "")
      foreach(_dir IN LISTS _dirs)
        if(EXISTS "${_dir}" OR _dir MATCHES "^\\$<")
          list(APPEND _kept "${_dir}")
        endif()
      endforeach()
      set_property(TARGET ${_target} PROPERTY INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
    endif()
  endforeach()
  get_property(_subdirs DIRECTORY "${directory}" PROPERTY SUBDIRECTORIES)
  foreach(_subdir IN LISTS _subdirs)
    _contact_state_drop_missing_include_dirs("${_subdir}")
  endforeach()
endfunction()

function(_contact_state_fixup_imported_targets)
  _contact_state_drop_missing_include_dirs("${CMAKE_SOURCE_DIR}")
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _contact_state_fixup_imported_targets)
