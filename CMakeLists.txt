cmake_minimum_required(VERSION 3.20)
project(agplan VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(AGPLAN_BUILD_PYTHON "Build the Python extension module" ON)
option(AGPLAN_BUILD_TESTS "Build the GoogleTest suite" OFF)
option(AGPLAN_WITH_OMPL "Find OMPL (baselines)" ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
if(AGPLAN_WITH_OMPL)
  # OMPL 1.5.2 on Debian defines no imported target and lists Boost .so files the -dev
  # package does not install; libompl.so brings its Boost runtimes, so link it alone.
  find_package(ompl QUIET)
  if(ompl_FOUND OR OMPL_FOUND)
    list(GET OMPL_LIBRARIES 0 AGPLAN_OMPL_LIBRARY)
    message(STATUS "agplan: OMPL ${OMPL_VERSION} at ${AGPLAN_OMPL_LIBRARY}")
  else()
    message(STATUS "agplan: OMPL not found; the RRT* baseline will not be built")
  endif()
endif()

set(AGPLAN_WARNINGS -Wall -Wextra)

# The vectorised kernel: one object library per ISA, -ffast-math confined to it. GCC needs
# -fno-builtin-sin/cos so it does not fuse them into sincos (which libmvec lacks).
set(AGPLAN_KERNEL_FLAGS -O3 -ffast-math -fno-builtin-sin -fno-builtin-cos -fno-builtin-sinf
    -fno-builtin-cosf -fno-math-errno)
set(AGPLAN_KERNEL_VARIANTS generic)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  list(APPEND AGPLAN_KERNEL_VARIANTS avx2 avx512)
endif()
# use_gather: GCC's generic tuning emulates gathers with scalar loads; the bilinear lookups
# are most of the kernel's time and real gathers make it about 16% faster on AVX-512.
set(AGPLAN_ISA_FLAGS_generic "")
set(AGPLAN_ISA_FLAGS_avx2 -march=x86-64-v3 -mtune-ctrl=use_gather)
set(AGPLAN_ISA_FLAGS_avx512 -march=x86-64-v4 -mprefer-vector-width=512 -mtune-ctrl=use_gather)
set(AGPLAN_KERNEL_OBJECTS)
foreach(isa IN LISTS AGPLAN_KERNEL_VARIANTS)
  add_library(agplan_kernel_${isa} OBJECT cpp/src/kernel_fast.cpp)
  target_include_directories(agplan_kernel_${isa} PRIVATE cpp/include cpp/src)
  target_link_libraries(agplan_kernel_${isa} PRIVATE Eigen3::Eigen)
  target_compile_definitions(agplan_kernel_${isa} PRIVATE AGPLAN_ISA=${isa})
  target_compile_options(agplan_kernel_${isa} PRIVATE ${AGPLAN_WARNINGS} ${AGPLAN_KERNEL_FLAGS}
                         ${AGPLAN_ISA_FLAGS_${isa}})
  list(APPEND AGPLAN_KERNEL_OBJECTS $<TARGET_OBJECTS:agplan_kernel_${isa}>)
endforeach()

add_library(agplan_core STATIC
  cpp/src/world.cpp
  cpp/src/problem.cpp
  cpp/src/kernel_exact.cpp
  cpp/src/evaluate.cpp
  cpp/src/dispatch.cpp
  cpp/src/pso.cpp
  cpp/src/route.cpp
  ${AGPLAN_KERNEL_OBJECTS})
add_library(agplan::core ALIAS agplan_core)
target_include_directories(agplan_core PUBLIC cpp/include PRIVATE cpp/src)
target_link_libraries(agplan_core PUBLIC Eigen3::Eigen Threads::Threads m)
target_compile_options(agplan_core PRIVATE ${AGPLAN_WARNINGS} -O2)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  target_compile_definitions(agplan_core PRIVATE AGPLAN_HAVE_X86_VARIANTS)
endif()

# Baselines: every .cpp under baselines/src joins one library; sources that need
# OMPL end in _ompl.cpp and are built only when OMPL was found.
file(GLOB AGPLAN_BASELINE_SOURCES CONFIGURE_DEPENDS baselines/src/*.cpp)
file(GLOB AGPLAN_BASELINE_BINDINGS CONFIGURE_DEPENDS baselines/bindings/*.cpp)
if(NOT AGPLAN_OMPL_LIBRARY)
  list(FILTER AGPLAN_BASELINE_SOURCES EXCLUDE REGEX "_ompl\\.cpp$")
  list(FILTER AGPLAN_BASELINE_BINDINGS EXCLUDE REGEX "_ompl\\.cpp$")
endif()
if(AGPLAN_BASELINE_SOURCES)
  add_library(agplan_baselines STATIC ${AGPLAN_BASELINE_SOURCES})
  target_compile_options(agplan_baselines PRIVATE ${AGPLAN_WARNINGS} -O2)
  target_include_directories(agplan_baselines PRIVATE cpp/src)
  set(_scope PUBLIC)
else()
  add_library(agplan_baselines INTERFACE)
  set(_scope INTERFACE)
endif()
target_include_directories(agplan_baselines ${_scope} baselines/include)
target_link_libraries(agplan_baselines ${_scope} agplan::core)
if(AGPLAN_OMPL_LIBRARY)
  target_include_directories(agplan_baselines SYSTEM ${_scope} ${OMPL_INCLUDE_DIRS})
  target_link_libraries(agplan_baselines ${_scope} ${AGPLAN_OMPL_LIBRARY})
  target_compile_definitions(agplan_baselines ${_scope} AGPLAN_HAVE_OMPL)
endif()

if(AGPLAN_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  python_add_library(_core MODULE
    cpp/bindings/module.cpp
    cpp/bindings/bind_world.cpp
    cpp/bindings/bind_model.cpp
    cpp/bindings/bind_route.cpp
    cpp/bindings/bind_planner.cpp
    cpp/bindings/bind_fleet.cpp
    ${AGPLAN_BASELINE_BINDINGS}
    WITH_SOABI)
  target_include_directories(_core PRIVATE cpp/bindings)
  target_link_libraries(_core PRIVATE agplan_baselines agplan::core pybind11::headers)
  target_compile_options(_core PRIVATE ${AGPLAN_WARNINGS})
  install(TARGETS _core DESTINATION agplan)
endif()

if(AGPLAN_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  file(GLOB AGPLAN_BASELINE_TESTS CONFIGURE_DEPENDS baselines/tests/*.cpp)
  if(NOT AGPLAN_OMPL_LIBRARY)
    list(FILTER AGPLAN_BASELINE_TESTS EXCLUDE REGEX "_ompl\\.cpp$")
  endif()
  add_executable(agplan_tests
    cpp/tests/test_world.cpp
    cpp/tests/test_model.cpp
    cpp/tests/test_planner.cpp
    cpp/tests/test_tracker.cpp
    cpp/tests/test_fleet.cpp
    cpp/tests/test_work_pool.cpp
    ${AGPLAN_BASELINE_TESTS})
  target_link_libraries(agplan_tests PRIVATE agplan_baselines agplan::core GTest::gtest
                        GTest::gtest_main)
  target_include_directories(agplan_tests PRIVATE cpp/src)
  target_compile_options(agplan_tests PRIVATE ${AGPLAN_WARNINGS})
  include(GoogleTest)
  gtest_discover_tests(agplan_tests)
endif()
