# The ROS 2 wheels' exported CMake targets name include folders of the host that built them
# (e.g. <pkg>::<pkg>__rosidl_generator_py: /opt/python/cp312-cp312/include/python3.12 and that
# host's numpy/_core/include), which do not exist here; CMake refuses to generate with them.
# The Makefile passes this file as CMAKE_PROJECT_INCLUDE: at the end of the configure step it
# replaces each such missing folder of an imported target with this machine's Python headers
# and numpy headers (those of the Python that builds the package, the venv's), and leaves every
# other folder as it is (a folder missing for another reason still fails as before).
function(_fxtsmc_rehome_build_host_include_folders)
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
  get_property(targets DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  foreach(target IN LISTS targets)
    get_target_property(folders "${target}" INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT folders)
      continue()
    endif()
    set(rehomed "")
    foreach(folder IN LISTS folders)
      if(NOT EXISTS "${folder}" AND folder MATCHES "/include/python3\\.[0-9]+$")
        list(APPEND rehomed ${Python3_INCLUDE_DIRS})
      elseif(NOT EXISTS "${folder}" AND folder MATCHES "/numpy/(_core|core)/include$")
        list(APPEND rehomed ${Python3_NumPy_INCLUDE_DIRS})
      else()
        list(APPEND rehomed "${folder}")
      endif()
    endforeach()
    list(REMOVE_DUPLICATES rehomed)
    set_target_properties("${target}" PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${rehomed}")
  endforeach()
endfunction()
cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _fxtsmc_rehome_build_host_include_folders)
