# The compiled closed loop mobman_pin._core (C++17, nanobind), built by scikit-build-core.
# Pinocchio is used header-only (its `pinocchio_headers` target and the compile definitions its
# CMake config gives); the robot model is rebuilt from arrays, so no libpinocchio is linked.
cmake_minimum_required(VERSION 3.18)
if(NOT DEFINED CMAKE_CXX_COMPILER AND NOT DEFINED ENV{CXX})
  find_program(MOBMAN_CXX NAMES c++ g++ clang++)
  if(NOT MOBMAN_CXX)
    message(FATAL_ERROR "mobman_pin needs a C++17 compiler to build its compiled core: "
                        "install one (Debian/Ubuntu: apt-get install g++) and run pip again")
  endif()
endif()
project(mobman_core LANGUAGES CXX)

# pip shows a build's output only with -v (without it: "Building editable for mobman_pin ...
# -" for minutes), so the build says on the terminal, when there is one, what it compiles and
# for how long; in the build log too (pip -v, CI).
set(MOBMAN_BUILD_NOTE "mobman_pin: compiling its C++ core (mobman_pin._core, Pinocchio's \
algorithms): about 2-3 min and up to 2 GB of memory on 2 cores; `pip install -v` shows each file")
message(STATUS "${MOBMAN_BUILD_NOTE}")
if(UNIX)
  execute_process(COMMAND sh -c "printf '\\n%s\\n' \"$1\" > /dev/tty" sh "${MOBMAN_BUILD_NOTE}"
                  OUTPUT_QUIET ERROR_QUIET)  # no terminal (CI, pip's log): nothing
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
# The cmeel wheels (pin's headers, Eigen, Boost) install under one prefix inside site-packages.
execute_process(COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
                OUTPUT_VARIABLE CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
list(APPEND CMAKE_PREFIX_PATH ${CMEEL_PREFIX})
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE)
find_package(nanobind CONFIG REQUIRED)
find_package(Eigen3 CONFIG REQUIRED)
find_package(Boost CONFIG REQUIRED COMPONENTS serialization)
# Pinocchio's config file pulls in its collision and parser dependencies; the header target
# needs none of them, so its targets file is read directly, and only its include folders and
# compile definitions are used: nothing of Pinocchio or Boost is linked.
find_path(PINOCCHIO_CMAKE_DIR pinocchioTargets.cmake PATHS ${CMEEL_PREFIX}/lib/cmake/pinocchio
          REQUIRED NO_DEFAULT_PATH)
include(${PINOCCHIO_CMAKE_DIR}/pinocchioTargets.cmake)
get_target_property(PINOCCHIO_INCLUDE_DIRS pinocchio::pinocchio_headers
                    INTERFACE_INCLUDE_DIRECTORIES)
get_target_property(PINOCCHIO_DEFINITIONS pinocchio::pinocchio_headers
                    INTERFACE_COMPILE_DEFINITIONS)
# Pinocchio raises Boost.MPL's list and vector limits to 30 (its default joint variant has 25
# types), which turns MPL's preprocessed headers off. The core's variant has 10 types
# (cpp/joint_collection.hpp), within the preprocessed limit of 20: without the two limits
# robot_dynamics.cpp compiles in ~150 MB less memory (issue 18, item 4; docs/speed.md).
list(FILTER PINOCCHIO_DEFINITIONS EXCLUDE REGEX "^BOOST_MPL_")

# The two longest files first (Ninja starts ready files in this order): robot_dynamics.cpp,
# the one that instantiates Pinocchio's algorithms (~40 s, ~1.5 GB), on one core from the start,
# and bindings.cpp (~0.5 GB) on the other while robot_dynamics.cpp is still small.
nanobind_add_module(_core NOMINSIZE
    cpp/robot_dynamics.cpp
    cpp/bindings.cpp
    cpp/boundary.cpp
    cpp/paper_dynamics.cpp
    cpp/generated_dynamics.cpp
    cpp/plant.cpp
    cpp/plant_batch.cpp
    cpp/gpi.cpp
    cpp/bspline_network.cpp
    cpp/adaptive_gpi.cpp
    cpp/kinematic_loop.cpp
    cpp/closed_loop.cpp
    cpp/contact_coupling.cpp
    cpp/contact_loop.cpp
    cpp/chunk_bindings.cpp
    cpp/contact_bindings.cpp
    cpp/delay_line.cpp
    cpp/wheel_odometry.cpp
    cpp/actuator_lag.cpp
    cpp/motor_lines.cpp
    cpp/realism.cpp
    cpp/realism_bindings.cpp
    cpp/bezier_reference.cpp
    cpp/cartesian_path.cpp
    cpp/disturbance_profile.cpp
    cpp/slip_layer.cpp
    cpp/slip_bindings.cpp
)
target_include_directories(_core PRIVATE ${PINOCCHIO_INCLUDE_DIRS})
target_compile_definitions(_core PRIVATE ${PINOCCHIO_DEFINITIONS})
target_link_libraries(_core PRIVATE Eigen3::Eigen Boost::headers)
# -O2, not -O3 (issue 18, measured: docs/speed.md, Install): the hot loop as fast or faster
# (scenario 4 adaptive 2.18 against 2.29 CPU s, medians of 8 alternating runs), ~10% less
# compile CPU, a binary 8% smaller; the last -O given wins over Release's -O3
target_compile_options(_core PRIVATE -O2)
# A file that instantiates Pinocchio's algorithms takes up to ~1.5 GB to compile, and Ninja runs
# cores + 1 or + 2 jobs by default (3 on 2 cores): at most one compile per core, and per 1.8 GB
# of the memory free when configuring (Ninja only; other generators keep their own -j)
cmake_host_system_information(RESULT MOBMAN_CORES QUERY NUMBER_OF_LOGICAL_CORES)
cmake_host_system_information(RESULT MOBMAN_FREE_MB QUERY AVAILABLE_PHYSICAL_MEMORY)
math(EXPR MOBMAN_JOBS "${MOBMAN_FREE_MB} / 1800")
if(MOBMAN_JOBS GREATER MOBMAN_CORES)
  set(MOBMAN_JOBS ${MOBMAN_CORES})
endif()
if(MOBMAN_JOBS LESS 1)
  set(MOBMAN_JOBS 1)
endif()
set_property(GLOBAL APPEND PROPERTY JOB_POOLS mobman_compile=${MOBMAN_JOBS})
set_property(TARGET _core PROPERTY JOB_POOL_COMPILE mobman_compile)
# nanobind's own sources too: outside the pool they were a third compiler beside two of the
# core's (the summed peak 2.07 GB)
if(TARGET nanobind-static)
  set_property(TARGET nanobind-static PROPERTY JOB_POOL_COMPILE mobman_compile)
endif()
# The checked build of the boundary tests (scripts/sanitizer_check.sh, issue 19): AddressSanitizer
# and UndefinedBehaviorSanitizer, any finding fatal, in a build folder of its own (never the
# installed core).
option(MOBMAN_SANITIZE "build the core with -fsanitize=address,undefined" OFF)
if(MOBMAN_SANITIZE)
  # -O0: under ASan, Pinocchio's templates took ~12 CPU minutes one file at -O1; at -O0 the
  # whole core builds in ~5 CPU minutes
  target_compile_options(_core PRIVATE -O0 -g -fno-omit-frame-pointer
                         -fsanitize=address,undefined -fno-sanitize-recover=all)
  target_link_options(_core PRIVATE -fsanitize=address,undefined)
endif()
install(TARGETS _core LIBRARY DESTINATION mobman_pin)
