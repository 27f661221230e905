# Builds raycga's Mitsuba 3 plugins out of tree against the pip wheels
# mitsuba==3.9.1 / drjit==1.5.0 (see shared notes: the definitions and the
# instruction set below must match the wheel's own build, or object layouts
# differ and plugins read garbage parameters).
cmake_minimum_required(VERSION 3.20)
project(raycga_plugins LANGUAGES CXX)

find_package(Python 3.9 REQUIRED COMPONENTS Interpreter)

function(raycga_pkg_dir out module)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c
      "import importlib.util, os; s = importlib.util.find_spec('${module}'); print(os.path.dirname(s.origin))"
    OUTPUT_VARIABLE dir OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0 OR NOT IS_DIRECTORY "${dir}")
    message(FATAL_ERROR "raycga: Python package '${module}' not found by ${Python_EXECUTABLE}; "
                        "install mitsuba==3.9.1 drjit==1.5.0 nanobind==2.14.0 first")
  endif()
  set(${out} "${dir}" PARENT_SCOPE)
endfunction()

raycga_pkg_dir(MI_DIR mitsuba)
raycga_pkg_dir(DR_DIR drjit)
raycga_pkg_dir(NB_DIR nanobind)

execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "import importlib.metadata as m; print(m.version('mitsuba'), m.version('drjit'))"
  OUTPUT_VARIABLE RAYCGA_VERSIONS OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT RAYCGA_VERSIONS STREQUAL "3.9.1 1.5.0")
  message(FATAL_ERROR "raycga plugins are tied to the ABI of mitsuba 3.9.1 / drjit 1.5.0, found: ${RAYCGA_VERSIONS}")
endif()

find_library(MI_LIB mitsuba PATHS "${MI_DIR}" NO_DEFAULT_PATH REQUIRED)
find_library(DR_CORE drjit-core PATHS "${DR_DIR}" NO_DEFAULT_PATH REQUIRED)
find_library(DR_EXTRA drjit-extra PATHS "${DR_DIR}" NO_DEFAULT_PATH REQUIRED)
find_library(NANOTHREAD nanothread PATHS "${DR_DIR}" NO_DEFAULT_PATH REQUIRED)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2")

add_library(raycga_mitsuba INTERFACE)
target_include_directories(raycga_mitsuba SYSTEM INTERFACE
  "${MI_DIR}/include" "${DR_DIR}/include" "${NB_DIR}/include"
  "${NB_DIR}/ext/robin_map/include")
target_include_directories(raycga_mitsuba INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/plugins")
target_compile_definitions(raycga_mitsuba INTERFACE
  MI_ENABLE_LLVM=1 MI_ENABLE_CUDA=1 MI_ENABLE_EMBREE=1 MI_ENABLE_AUTODIFF=1 LITTLE_ENDIAN)
target_compile_options(raycga_mitsuba INTERFACE -fno-strict-aliasing -Wall -Wno-unused-parameter)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  # The wheel's libmitsuba uses AVX2/FMA; Dr.Jit's 3-vector layout needs at least SSE4.2.
  target_compile_options(raycga_mitsuba INTERFACE -march=x86-64-v3)
endif()
target_link_libraries(raycga_mitsuba INTERFACE "${MI_LIB}" "${DR_CORE}" "${DR_EXTRA}" "${NANOTHREAD}")

set(RAYCGA_PLUGINS paraboloid spheroid hyperboloid catadioptric)
foreach(name IN LISTS RAYCGA_PLUGINS)
  add_library(${name} MODULE plugins/${name}.cpp)
  target_link_libraries(${name} PRIVATE raycga_mitsuba)
  set_target_properties(${name} PROPERTIES PREFIX "" CXX_VISIBILITY_PRESET default
    # Installed as <site-packages>/raycga/plugins/<name>.so: find libmitsuba & drjit beside.
    INSTALL_RPATH "$ORIGIN/../../mitsuba;$ORIGIN/../../drjit;${MI_DIR};${DR_DIR}"
    BUILD_RPATH "${MI_DIR};${DR_DIR}")
  install(TARGETS ${name} LIBRARY DESTINATION raycga/plugins)
endforeach()

# The demo scenes travel with the package (raycga demo after a plain pip install).
install(DIRECTORY scenes/ DESTINATION raycga/scenes FILES_MATCHING PATTERN "*.xml"
  PATTERN "*.json" PATTERN "*.exr" PATTERN "*.png")
