# The Python module `apes` (docs/python.md): the C++ extension _apes (src/module.cpp, pybind11)
# inside the pure-Python package apes/ (the spaces, Gymnasium's registration). Both land in
# <build>/python/apes, importable with PYTHONPATH=<build>/python, and are installed under
# APES_PYTHON_INSTALL_DIR, relative to the install prefix (the interpreter's site directory's path
# under /usr by default: lib/python3/dist-packages on Debian). With the Stack domain
# (APES_WITH_STACK) the module binds it too, and links Bullet. Everything comes from Debian's packages:
# pybind11-dev, python3-dev (scripts/install-deps.sh --python); the interpreter is Debian's
# /usr/bin/python3 unless Python3_EXECUTABLE says otherwise.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG REQUIRED)

set(apes_py_dir ${CMAKE_BINARY_DIR}/python/apes)
pybind11_add_module(apes_python MODULE NO_EXTRAS src/module.cpp)
set_target_properties(apes_python PROPERTIES OUTPUT_NAME _apes LIBRARY_OUTPUT_DIRECTORY ${apes_py_dir})
target_link_libraries(apes_python PRIVATE apes::apes apes_build_flags)
if(APES_WITH_STACK)
  target_link_libraries(apes_python PRIVATE apes::stack)
  target_compile_definitions(apes_python PRIVATE APES_PYTHON_STACK=1)
endif()
configure_file(apes/__init__.py ${apes_py_dir}/__init__.py COPYONLY)

set(apes_py_site lib/python3/site-packages)
if(Python3_SITEARCH MATCHES "^/usr/(.+)$")
  set(apes_py_site ${CMAKE_MATCH_1})
endif()
set(APES_PYTHON_INSTALL_DIR ${apes_py_site} CACHE STRING
    "Where the Python package apes is installed, relative to CMAKE_INSTALL_PREFIX")
install(TARGETS apes_python LIBRARY DESTINATION ${APES_PYTHON_INSTALL_DIR}/apes)
install(FILES apes/__init__.py DESTINATION ${APES_PYTHON_INSTALL_DIR}/apes)

if(APES_BUILD_TESTS)
  # The C++ reference episodes the tests compare the module's environments with, step by step.
  add_executable(apes_py_reference tests/reference_episode.cpp)
  target_link_libraries(apes_py_reference PRIVATE apes::apes apes_build_flags)
  if(APES_WITH_STACK)
    target_link_libraries(apes_py_reference PRIVATE apes::stack)
    target_compile_definitions(apes_py_reference PRIVATE APES_PYTHON_STACK=1)
  endif()
  set_target_properties(apes_py_reference PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
  set(apes_py_test "python: the environments against C++, the vector environment, training through the command, runs and policies (pytest)")
  add_test(NAME ${apes_py_test}
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(${apes_py_test} PROPERTIES ENVIRONMENT
                       "PYTHONPATH=${CMAKE_BINARY_DIR}/python;APES_PY_REFERENCE=$<TARGET_FILE:apes_py_reference>")
endif()
