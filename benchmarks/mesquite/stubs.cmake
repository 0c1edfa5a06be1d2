# Stubs for the two TriBITS macros that Mesquite's standalone CMake build
# still calls.  Passed to CMake as -DCMAKE_PROJECT_INCLUDE=<this file>, so it
# is read right after Mesquite's top-level project() call.

# TRIBITS_EXCLUDE_FILES(<files...>): only affects TriBITS source packaging.
if(NOT COMMAND TRIBITS_EXCLUDE_FILES)
  macro(TRIBITS_EXCLUDE_FILES)
  endmacro()
endif()

# TRIBITS_INCLUDE_DIRECTORIES([REQUIRED_DURING_INSTALLATION_TESTING] dirs...):
# forward the directories to plain include_directories().
if(NOT COMMAND TRIBITS_INCLUDE_DIRECTORIES)
  macro(TRIBITS_INCLUDE_DIRECTORIES)
    set(_msq_stub_dirs ${ARGN})
    list(REMOVE_ITEM _msq_stub_dirs REQUIRED_DURING_INSTALLATION_TESTING)
    if(_msq_stub_dirs)
      include_directories(${_msq_stub_dirs})
    endif()
    unset(_msq_stub_dirs)
  endmacro()
endif()
